//! PLY reader.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = tactile_core::io::ply::parse(data, None);
});
