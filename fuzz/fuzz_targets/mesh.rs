//! Mesh readers (STL, OBJ, COLLADA), chosen by the first byte.
#![no_main]
libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    use tactile_core::hand::TriangleMesh;
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    match kind % 3 {
        0 => {
            let _ = TriangleMesh::parse_stl(rest, "fuzz.stl");
        }
        1 => {
            if let Ok(t) = std::str::from_utf8(rest) {
                let _ = TriangleMesh::parse_obj(t, "fuzz.obj");
            }
        }
        _ => {
            if let Ok(t) = std::str::from_utf8(rest) {
                let _ = TriangleMesh::parse_dae(t, "fuzz.dae");
            }
        }
    }
});
