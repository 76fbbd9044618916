//! PCD reader: any bytes give a cloud or an error, never a panic, hang or huge allocation.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = tactile_core::io::pcd::parse(data, None);
});
