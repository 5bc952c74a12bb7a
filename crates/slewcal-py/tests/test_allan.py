"""slewcal.allan against allantools (an independent implementation, a dev-only dependency):
the overlapping Allan deviation of the same data on the same τ grid to 1e-9 relative, for
rates (allantools' frequency data) and increments (their cumulative sum as phase data); and
the refusals of a record the analysis cannot use."""

import numpy as np
import pytest

import slewcal

allantools = pytest.importorskip("allantools")

RATE_HZ = 100.0
N = 30_000


def record(seed, increments=False):
    """A record at rest: Earth-rate-like gyro offsets and a gravity-like accelerometer, white
    noise and a random walk on every channel."""
    rng = np.random.default_rng(seed)
    h = 1.0 / RATE_HZ
    t = np.arange(N) * h
    mean = np.array([1e-5, 4.9e-5, 5.4e-5, 0.1, -0.2, 9.8])
    white = np.array([3e-4, 3e-4, 3e-4, 2e-3, 2e-3, 2e-3]) / np.sqrt(h)
    walk = np.cumsum(rng.standard_normal((N, 6)), axis=0) * 1e-6
    y = mean + white * rng.standard_normal((N, 6)) + walk
    if increments:
        y = y * h
    return np.column_stack([t, y])


def test_xval_oadev_of_rates_equals_allantools():
    imu = record(1)
    r = slewcal.allan(imu, imu_format="rates")
    tau = r["tau_s"]
    assert r["adev"].shape == (len(tau), 6)
    assert tau[0] == pytest.approx(1.0 / RATE_HZ)
    for c in range(6):
        taus, adev, _, _ = allantools.oadev(imu[:, 1 + c], rate=RATE_HZ, data_type="freq", taus=tau)
        np.testing.assert_allclose(taus, tau, rtol=1e-12)  # m / rate against m τ₀
        np.testing.assert_allclose(r["adev"][:, c], adev, rtol=1e-9, atol=0)
        assert np.all(r["lower"][:, c] < r["adev"][:, c])
        assert np.all(r["adev"][:, c] < r["upper"][:, c])


def test_xval_oadev_of_increments_equals_allantools_on_their_phase():
    imu = record(2, increments=True)
    r = slewcal.allan(imu, imu_format="increments")
    tau = r["tau_s"]
    for c in range(6):
        # The first row's increment covers an unknown interval: the phase starts at that row.
        phase = np.concatenate([[0.0], np.cumsum(imu[1:, 1 + c])])
        taus, adev, _, _ = allantools.oadev(phase, rate=RATE_HZ, data_type="phase", taus=tau)
        np.testing.assert_allclose(taus, tau, rtol=1e-12)  # m / rate against m τ₀
        np.testing.assert_allclose(r["adev"][:, c], adev, rtol=1e-9, atol=0)


def test_allan_terms_and_exports_are_there():
    r = slewcal.allan(record(3))
    assert len(r["channels"]) == 6
    gyro_n = r["channels"][0]["terms"]["white"]["value"]
    assert gyro_n == pytest.approx(3e-4, rel=0.05)
    assert r["kalibr"]["update_rate"] == pytest.approx(RATE_HZ)
    assert r["noise"]["arw_rad_sqrt_s"] >= gyro_n
    assert r["reported"].startswith("fit")


@pytest.mark.parametrize(
    "spoil, message",
    [
        (lambda a: a.__setitem__((500, 3), np.nan), r"imu row 500, column `gyro_z_rad_s`"),
        (lambda a: a.__setitem__((slice(700, None), 0), a[700:, 0] + 1.0), r"imu row 700, column `time_s`: gap"),
        (lambda a: a.__setitem__((slice(1000, 1200), 5), 50.0), r"imu row 1000, column `accel_y_m_s2`.*saturated"),
    ],
)
def test_allan_refuses_a_gap_a_nan_and_a_saturated_channel(spoil, message):
    imu = record(4)
    spoil(imu)
    with pytest.raises(ValueError, match=message):
        slewcal.allan(imu)


def test_allan_refuses_a_short_record():
    with pytest.raises(ValueError, match="has 99 samples"):
        slewcal.allan(record(5)[:99])


def test_allan_of_a_file_is_the_allan_of_its_rows(tmp_path):
    # The same record as slewcal's CSV (streamed) and as an EuRoC CSV (read whole, ns stamps):
    # the Allan deviation of the rows, and allantools' to 1e-9.
    imu = record(3)
    ns = np.round(imu[:, 0] * 1e9).astype(np.int64)
    csv = tmp_path / "rest.csv"
    rows = "\n".join(",".join(repr(float(x)) for x in r) for r in imu)
    csv.write_text("time_s,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2\n" + rows + "\n")
    euroc = tmp_path / "data.csv"
    euroc.write_text(
        "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
        "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n"
        + "\n".join(f"{n}," + ",".join(repr(float(x)) for x in r[1:]) for n, r in zip(ns, imu))
        + "\n"
    )
    want = slewcal.allan(imu)
    for path, options in [(str(csv), None), (euroc, {"format": "euroc"}), (euroc, None)]:
        got = slewcal.allan(path, imu_options=options)
        np.testing.assert_allclose(got["tau_s"], want["tau_s"], rtol=1e-12)
        np.testing.assert_allclose(got["adev"], want["adev"], rtol=1e-9)
        assert got["samples"] == N
    for c in range(6):
        _, adev, _, _ = allantools.oadev(imu[:, 1 + c], rate=RATE_HZ, data_type="freq", taus=want["tau_s"])
        np.testing.assert_allclose(got["adev"][:, c], adev, rtol=1e-9)
    with pytest.raises(ValueError, match="imu_options"):
        slewcal.allan(imu, imu_options={"format": "euroc"})
    with pytest.raises(ValueError, match="allowed keys"):
        slewcal.allan(euroc, imu_options={"max_gap_s": 1.0})
