//! libFuzzer target: the CSV column reader (`render --scalar FILE.csv:COLUMN`). The first byte
//! picks the column name, so both found and missing columns are exercised.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let (name, rest) = match data.split_first() {
        Some((b, rest)) => (
            ["local", "global", "vertex", "", "a\"b"][*b as usize % 5],
            rest,
        ),
        None => ("local", data),
    };
    match meshsal::io::csv::parse_csv_column(rest, name) {
        Ok(values) => assert!(values.len() <= rest.len()),
        Err(e) => assert!(!e.contains('\n'), "one line: {e}"),
    }
});
