//! Dataset manifest reader, and its rewrite (unknown keys kept) read back.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("dataset.toml");
    if let Ok(text) = std::str::from_utf8(data)
        && let Ok(m) = tactile_core::dataset::Manifest::parse(text, path)
        && let Ok(again) = m.to_toml()
    {
        let _ = tactile_core::dataset::Manifest::parse(&again, path);
    }
});
