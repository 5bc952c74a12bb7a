"""IMU logs written by their own tools' libraries read back as the same samples, bit for bit:
a ROS 2 bag in MCAP from mcap-ros2-support and a ROS 1 bag from rosbags (test-only packages,
installed by .ci/run), and an EuRoC-layout CSV; estimating from each file gives the states of
estimating from the simulated rows."""

import os
from pathlib import Path

import numpy as np
import pytest

import slewcal

mcap_ros2_writer = pytest.importorskip("mcap_ros2.writer")
rosbags_rosbag1 = pytest.importorskip("rosbags.rosbag1")
rosbags_typesys = pytest.importorskip("rosbags.typesys")
if os.environ.get("CI"):
    # .ci/run installs them: on CI a missing one is a failure, not a skip.
    import mcap_ros2.writer  # noqa: F401
    import rosbags.rosbag1  # noqa: F401

# sensor_msgs/msg/Imu with its dependencies, as rosbag2 stores the message definition.
IMU_MSGDEF = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""

UNIX_NS = 1_700_000_000_123_456_789


@pytest.fixture(scope="module")
def record():
    s = slewcal.Scenario.default()
    s["calibration.duration_s"] = 20.0
    sim = slewcal.simulate(s, "baseball_stitch", seed=5)
    imu = sim["imu"]
    ns = np.round(imu[:, 0] * 1e9).astype(np.int64)
    # The simulated times are k·dt, within an ulp of whole ns: the rows take the ns stamps'
    # seconds (ns / 1e9, as every reader makes them), so that every format holds them exactly.
    assert np.max(np.abs(ns / 1e9 - imu[:, 0])) < 1e-12
    imu = imu.copy()
    imu[:, 0] = ns / 1e9
    sim = dict(sim, imu=imu)
    return s, sim, ns


def write_mcap(path, ns, imu, t0_ns):
    with open(path, "wb") as f:
        w = mcap_ros2_writer.Writer(f)
        schema = w.register_msgdef("sensor_msgs/msg/Imu", IMU_MSGDEF)
        for k, (n, row) in enumerate(zip(ns + t0_ns, imu)):
            n = int(n)
            msg = {
                "header": {"stamp": {"sec": n // 10**9, "nanosec": n % 10**9}, "frame_id": "imu_link"},
                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                "orientation_covariance": [-1.0] + [0.0] * 8,
                "angular_velocity": {"x": row[1], "y": row[2], "z": row[3]},
                "angular_velocity_covariance": [0.0] * 9,
                "linear_acceleration": {"x": row[4], "y": row[5], "z": row[6]},
                "linear_acceleration_covariance": [0.0] * 9,
            }
            w.write_message("/imu/data", schema, msg, log_time=n + 500_000, publish_time=n, sequence=k)
        w.finish()


def write_rosbag1(path, ns, imu, t0_ns):
    ts = rosbags_typesys.get_typestore(rosbags_typesys.Stores.ROS1_NOETIC)
    T = ts.types
    Imu, Header, Time = T["sensor_msgs/msg/Imu"], T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Quaternion, Vector3 = T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    with rosbags_rosbag1.Writer(Path(path)) as writer:
        conn = writer.add_connection("/imu0", Imu.__msgtype__, typestore=ts)
        writer.add_connection("/chatter", T["std_msgs/msg/String"].__msgtype__, typestore=ts)
        for k, (n, row) in enumerate(zip(ns + t0_ns, imu)):
            n = int(n)
            msg = Imu(
                header=Header(seq=k, stamp=Time(sec=n // 10**9, nanosec=n % 10**9), frame_id="imu"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=np.zeros(9),
                angular_velocity=Vector3(x=row[1], y=row[2], z=row[3]),
                angular_velocity_covariance=np.zeros(9),
                linear_acceleration=Vector3(x=row[4], y=row[5], z=row[6]),
                linear_acceleration_covariance=np.zeros(9),
            )
            writer.write(conn, n + 250_000, ts.serialize_ros1(msg, Imu.__msgtype__))


def write_euroc(path, ns, imu):
    with open(path, "w") as f:
        f.write("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
                "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n")
        for n, row in zip(ns, imu):
            f.write(f"{n}," + ",".join(repr(float(x)) for x in row[1:]) + "\n")


def test_every_format_reads_the_same_samples_bit_for_bit(record, tmp_path):
    _, sim, ns = record
    imu = sim["imu"]
    write_mcap(tmp_path / "imu.mcap", ns, imu, 0)
    write_rosbag1(tmp_path / "imu.bag", ns, imu, 0)
    write_euroc(tmp_path / "data.csv", ns, imu)
    for name, fmt in [("imu.mcap", "mcap_ros2"), ("imu.bag", "rosbag1"), ("data.csv", "euroc")]:
        got = slewcal.read_imu(tmp_path / name)
        assert got["read"]["file_format"] == fmt
        assert got["read"]["duplicates_dropped"] == 0
        assert got["imu_format"] == "rates"
        assert got["imu"].tobytes() == imu.tobytes(), name
    # Unix stamps from the first sample: the same samples again.
    write_mcap(tmp_path / "unix.mcap", ns, imu, UNIX_NS)
    write_rosbag1(tmp_path / "unix.bag", ns, imu, UNIX_NS)
    for name in ["unix.mcap", "unix.bag"]:
        got = slewcal.read_imu(tmp_path / name, time_zero="first")
        assert got["imu"].tobytes() == imu.tobytes(), name
    # The log times: 0.5 ms (MCAP) and 0.25 ms (ROS 1) after the stamps, from the first.
    for name, delay in [("imu.mcap", 500_000), ("imu.bag", 250_000)]:
        got = slewcal.read_imu(tmp_path / name, stamp="log")
        assert np.array_equal(got["imu"][:, 0], (ns + delay) / 1e9), name
        assert got["imu"][:, 1:].tobytes() == imu[:, 1:].tobytes()
    # A topic that is not there names the bag's topics.
    with pytest.raises(ValueError, match=r"no messages on topic `/imu1`.*`/imu0`"):
        slewcal.read_imu(tmp_path / "imu.bag", topic="/imu1")


def test_estimate_from_each_file_is_the_estimate_from_the_rows(record, tmp_path):
    s, sim, ns = record
    imu = sim["imu"]
    write_mcap(tmp_path / "imu.mcap", ns, imu, UNIX_NS)
    write_rosbag1(tmp_path / "imu.bag", ns, imu, UNIX_NS)
    rows = slewcal.estimate(s, imu, fixes=sim["fixes"], calibration="baseball_stitch")["estimate"]
    for name, fmt in [("imu.mcap", "mcap_ros2"), ("imu.bag", "rosbag1")]:
        got = slewcal.estimate(
            s, tmp_path / name, fixes=sim["fixes"], calibration="baseball_stitch",
            imu_options={"time_zero": "first"},
        )["estimate"]
        assert got["imu_file"] == str(tmp_path / name)
        assert got["imu_file_format"] == fmt
        for key in ["states", "compensation", "nis_mean", "residual_rms_m", "consistency"]:
            assert got[key] == rows[key], (name, key)


def test_a_bad_log_names_the_message(record, tmp_path):
    _, sim, ns = record
    imu = sim["imu"].copy()
    imu[[40, 41]] = imu[[41, 40]]
    write_rosbag1(tmp_path / "swapped.bag", np.round(imu[:, 0] * 1e9).astype(np.int64), imu, 0)
    with pytest.raises(ValueError, match=r"swapped.bag: message 41 of topic `/imu0` \(counted from 0\): header.stamp: time 0.4 s does not increase"):
        slewcal.read_imu(tmp_path / "swapped.bag")
    with pytest.raises(ValueError, match="time_zero"):
        slewcal.read_imu(tmp_path / "swapped.bag", time_zero="start")
    with pytest.raises(ValueError, match="imu_options"):
        slewcal.estimate(slewcal.Scenario.default(), sim["imu"], imu_options={"topic": "/x"})
