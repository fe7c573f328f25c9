//! libFuzzer target: the Princeton benchmark's `.seg` reader, then preparing the labels on a
//! tetrahedron (4 faces) when the count fits.
#![no_main]

use std::path::Path;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz.seg");
    match meshsal::segmentation::psb::parse_seg(text, path) {
        Ok(labels) if labels.len() == 4 => {
            let mesh = meshsal::TriMesh::new(
                vec![
                    [0.0, 0.0, 0.0],
                    [1.0, 0.0, 0.0],
                    [0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0],
                ],
                vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
            );
            let eval = meshsal::segmentation::EvalMesh::new(&mesh).expect("a valid tetrahedron");
            let _ = eval.prepare(&labels);
        }
        Ok(_) => {}
        Err(e) => assert!(e.to_string().starts_with("fuzz.seg") && !e.to_string().contains('\n')),
    }
});
