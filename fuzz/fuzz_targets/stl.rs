//! libFuzzer target: the STL reader, then cleaning and the topology report, on any bytes.
//! Errors are fine; a panic, a hang or an error that is not one line naming the file is a bug.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    meshsal_fuzz::mesh("fuzz.stl", data);
});
