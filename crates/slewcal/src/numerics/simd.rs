//! The one AVX2 dispatch: `avx2_dispatch!` defines a function that runs its body compiled
//! for AVX2 where the CPU has it and as plain code otherwise. Only AVX2 is enabled, not FMA,
//! so both builds round alike and give bitwise the same result; the body is written as plain
//! loops marked `#[inline(always)]` so that all of it is compiled with the caller's features.

/// `avx2_dispatch! { /// doc
/// vis fn name(a: A, b: B) -> R => body }` defines `name`, which calls `body(a, b)`
/// through a copy compiled with `#[target_feature(enable = "avx2")]` when
/// `is_x86_feature_detected!("avx2")`, and directly otherwise (and on other architectures).
macro_rules! avx2_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $body:path
    ) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn with_avx2($($arg: $ty),*) $(-> $ret)? {
                    $body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, the only feature `with_avx2` is compiled
                    // for.
                    return unsafe { with_avx2($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

pub(crate) use avx2_dispatch;
