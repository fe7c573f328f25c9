#!/usr/bin/env bash
# Runs fuzz targets for SECONDS each, two at a time, at the lowest priority, and prints one line
# per target: its runs, seconds and corpus size (from libFuzzer's closing lines).
#   fuzz/run.sh SECONDS [TARGET…]     (default: every target; seeds from examples/fuzz_seeds.rs)
set -euo pipefail
cd "$(dirname "$0")"
secs=${1:-600}; shift || true
targets=("$@"); [ ${#targets[@]} -gt 0 ] || targets=(obj off ply stl npy csv seg)
mkdir -p logs artifacts
[ -d corpus/obj ] || (cd .. && cargo run --release --example fuzz_seeds -- fuzz/corpus)
cargo fuzz build --sanitizer none -O
# run the built binaries directly: `cargo fuzz run` would rebuild (at nice 19, slowly) whenever
# the library's sources changed since, and the two parallel runs would wait on cargo's lock
bin="target/$(rustc -vV | sed -n 's/^host: //p')/release"
# a panic aborts at once as a crash (symbolizing a backtrace of these binaries under load once
# took longer than -timeout and was reported as a timeout); rerun the artifact for the trace
export RUST_BACKTRACE=0
run_one() {
  local t=$1
  local rc=0
  mkdir -p "artifacts/$t"
  nice -n 19 "$bin/$t" "corpus/$t" \
    -max_total_time="$secs" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
    -artifact_prefix="artifacts/$t/" -print_final_stats=1 > "logs/$t.log" 2>&1 || rc=$?
  echo "$t: exit $rc $(grep -E '^Done [0-9]+ runs' "logs/$t.log" || echo 'no Done line')" \
       "$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "logs/$t.log" | head -1)"
}
i=0
for t in "${targets[@]}"; do
  run_one "$t" &
  i=$((i + 1))
  if [ $((i % 2)) -eq 0 ]; then wait; fi
done
wait
