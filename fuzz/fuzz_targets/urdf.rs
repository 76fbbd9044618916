//! URDF loader (parse and checks: cycles, roots, mimics, numbers).
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = tactile_core::hand::RobotModel::parse(
            text,
            "fuzz.urdf",
            None,
            &tactile_core::hand::SearchPath::default(),
        );
    }
});
