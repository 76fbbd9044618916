//! Grasp recording reader (CSV with metadata comments) and its checks against the bundled hand.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(mut r) = tactile_core::hand::recording::Recording::parse_csv(text, "fuzz.csv", None)
        && let Ok(model) = tactile_core::hand::bundled::rh8d(r.metadata.hand)
    {
        let _ = r.check_limits(
            &model,
            tactile_core::hand::recording::OutOfRange::Clamp,
            "fuzz.csv",
        );
        let _ = r.actuators_at(0.5);
    }
});
