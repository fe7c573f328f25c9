//! libFuzzer target: the `.npy` reader (`render --scalar FILE.npy`, saliency folders).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    if let Ok((shape, values)) = meshsal::io::npy::parse_npy(data) {
        // the element count of the shape is the number of values returned
        assert_eq!(shape.iter().product::<usize>(), values.len());
    }
});
