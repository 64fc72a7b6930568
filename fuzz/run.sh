#!/usr/bin/env bash
# Runs hortbench's fuzz targets with cargo-fuzz, each for a fixed time, and
# prints one line per target: executions, final coverage (libFuzzer's
# `cov:`), corpus size and crashes found. Usage, from the crate root:
#
#   fuzz/run.sh [SECONDS] [TARGET...]     (default: 600 s, every target)
#   FUZZ_PROFILE=dev fuzz/run.sh 5        (CI smoke: an unoptimised build)
#
# Needs the nightly toolchain (installed with rustup when absent) and
# cargo-fuzz (installed with `cargo install cargo-fuzz` when absent).
# Options: -s none (no sanitizer), -a (debug assertions: integer overflow
# panics), -rss_limit_mb=2048, -timeout=10, -max_len=4096. Crashes are kept
# under fuzz/artifacts/<target>/; the exit code is 1 when one was found.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-600}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=($(sed -n 's/^name = "\(.*\)"$/\1/p' fuzz/Cargo.toml | grep -v '^hortbench-fuzz$'))
fi
if ! cargo +nightly --version >/dev/null 2>&1; then
  echo "installing the nightly toolchain" >&2
  rustup toolchain install nightly --profile minimal >&2
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "installing cargo-fuzz" >&2
  cargo install cargo-fuzz --locked >&2
fi
profile=()
[ "${FUZZ_PROFILE:-release}" = dev ] && profile=(--dev)
export CARGO_TARGET_DIR="${FUZZ_TARGET_DIR:-fuzz/target}"
found=0
printf '%-12s %8s %12s %8s %8s %s\n' target seconds executions cov corpus crashes
for t in "${targets[@]}"; do
  log=$(mktemp)
  mkdir -p "fuzz/corpus/$t"
  set +e
  cargo +nightly fuzz run "${profile[@]}" -s none -a "$t" "fuzz/corpus/$t" -- \
    -max_total_time="$secs" -rss_limit_mb=2048 -timeout=10 -max_len=4096 -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')
  corpus=$(ls "fuzz/corpus/$t" | wc -l)
  crashes=$(ls "fuzz/artifacts/$t" 2>/dev/null | wc -l)
  if [ "$rc" -ne 0 ]; then
    found=1
    echo "== $t: cargo fuzz exited $rc; its last lines:" >&2
    tail -20 "$log" >&2
  fi
  printf '%-12s %8s %12s %8s %8s %s\n' "$t" "$secs" "${runs:-?}" "${cov:-?}" "$corpus" "$crashes"
  rm -f "$log"
done
exit "$found"
