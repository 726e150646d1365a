#!/usr/bin/env bash
# Runs the libFuzzer targets of a NLGEO_FUZZ build for a bounded time each (what
# `bash scripts/setup.sh fuzz` does after building them):
#
#   tests/fuzz/run.sh [BUILD_DIR [TARGET...]]      default build-fuzz, targets mesh scene expression
#
# For each target: replay tests/fuzz/regressions/TARGET, then fuzz from a fresh copy of
# tests/fuzz/corpus/TARGET (in BUILD_DIR/fuzz-run/TARGET/corpus, artifacts next to it) with
# -max_total_time=$NLGEO_FUZZ_SECONDS (default 60) -timeout=5 -rss_limit_mb=512 -malloc_limit_mb=512
# and the target's dictionary, and print the executions per second and the corpus size.
# NLGEO_FUZZ_ARGS adds libFuzzer flags (exploration: NLGEO_FUZZ_ARGS="-fork=2 -ignore_crashes=1").
# Exits non-zero when any run crashed, leaked, timed out, ran out of memory or printed a sanitizer
# report (also when -ignore_crashes let it carry on).
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$(cd "${1:-$root/build-fuzz}" && pwd)"
shift || true
targets=("$@")
((${#targets[@]})) || targets=(mesh scene expression)
seconds="${NLGEO_FUZZ_SECONDS:-60}"
read -r -a extra <<<"${NLGEO_FUZZ_ARGS:-}"

# A smaller quarantine than the default 256 MB keeps the fuzzers well below the 512 MB limit.
export ASAN_OPTIONS="detect_leaks=1:allocator_may_return_null=0:quarantine_size_mb=64:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"
if [ -f "$root/tests/fuzz/lsan.supp" ]; then
  export LSAN_OPTIONS="suppressions=$root/tests/fuzz/lsan.supp:print_suppressions=0:${LSAN_OPTIONS:-}"
fi
# What a run's log holds when it found something (libFuzzer's own deadly-signal, timeout, OOM,
# leak and crash reports and the sanitizers' reports).
findings='ERROR: (AddressSanitizer|LeakSanitizer|UndefinedBehaviorSanitizer|libFuzzer)|runtime error:|==[0-9]+== ?ERROR|SUMMARY: (Address|Leak|UndefinedBehavior)Sanitizer|Test unit written to|crash-|timeout-|oom-|leak-'

failed=()
summary=()
for t in "${targets[@]}"; do
  exe="$build/tests/fuzz/fuzz_$t"
  if [ ! -x "$exe" ]; then
    echo "fuzz: $exe is not built (cmake --build $build --target fuzz_$t)" >&2
    failed+=("$t(not built)")
    continue
  fi
  work="$build/fuzz-run/$t"
  rm -rf "$work"
  mkdir -p "$work/corpus" "$work/artifacts"
  cp -R "$root/tests/fuzz/corpus/$t/." "$work/corpus/"
  dict=()
  [ -f "$root/tests/fuzz/$t.dict" ] && dict=("-dict=$root/tests/fuzz/$t.dict")

  # 1. The regressions: each committed input once.
  mapfile -t regressions < <(find "$root/tests/fuzz/regressions/$t" -type f ! -name '.*' 2>/dev/null | sort)
  if ((${#regressions[@]})); then
    if ! "$exe" -timeout=5 -rss_limit_mb=512 -malloc_limit_mb=512 "-artifact_prefix=$work/artifacts/regression-" \
         "${regressions[@]}" >"$work/regressions.log" 2>&1; then
      echo "fuzz: fuzz_$t fails on a committed regression input:" >&2
      grep -E "^Running: |$findings" "$work/regressions.log" | head -20 >&2
      failed+=("$t(regression)")
    else
      echo "fuzz: fuzz_$t replays its ${#regressions[@]} regression inputs cleanly"
    fi
  fi

  # 2. The bounded fuzzing run.
  echo "fuzz: fuzz_$t for ${seconds}s from $(find "$work/corpus" -type f | wc -l) seed inputs (log: $work/fuzz.log)"
  start=$(date +%s)
  "$exe" "-max_total_time=$seconds" -timeout=5 -rss_limit_mb=512 -malloc_limit_mb=512 -print_final_stats=1 \
    "-artifact_prefix=$work/artifacts/" "${dict[@]}" "${extra[@]}" "$work/corpus" >"$work/fuzz.log" 2>&1
  rc=$?
  elapsed=$(($(date +%s) - start))
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$work/fuzz.log" | grep -oE '[0-9]+$' | tail -1)
  rate=$(grep -oE 'stat::average_exec_per_sec: *[0-9]+' "$work/fuzz.log" | grep -oE '[0-9]+$' | tail -1)
  rss=$(grep -oE 'stat::peak_rss_mb: *[0-9]+' "$work/fuzz.log" | grep -oE '[0-9]+$' | tail -1)
  cov=$(grep -oE 'cov: [0-9]+ ft: [0-9]+' "$work/fuzz.log" | tail -1)
  if [ -z "$rate" ]; then  # -fork mode prints "#EXECS: cov: .. exec/s RATE .." lines instead of final stats
    last=$(grep -E '^#[0-9]+: cov: ' "$work/fuzz.log" | tail -1)
    execs=$(grep -oE '^#[0-9]+' <<<"$last" | tr -d '#')
    rate=$(grep -oE 'exec/s [0-9]+' <<<"$last" | grep -oE '[0-9]+$')
  fi
  files=$(find "$work/corpus" -type f | wc -l)
  bytes=$(du -sb "$work/corpus" | cut -f1)
  artifacts=$(find "$work/artifacts" -type f ! -name 'regression-*' | wc -l)
  line="fuzz_$t: ${elapsed}s, ${execs:-?} executions, ${rate:-?} exec/s, ${cov:-cov ?}, corpus ${files} files / ${bytes} bytes, peak RSS ${rss:-?} MB, exit ${rc}, ${artifacts} artifacts"
  echo "$line"
  summary+=("$line")
  if [ "$rc" -ne 0 ] || [ "$artifacts" -gt 0 ] || grep -qE "$findings" "$work/fuzz.log"; then
    echo "fuzz: fuzz_$t FOUND A PROBLEM; report (from $work/fuzz.log):" >&2
    grep -E -A25 "$findings" "$work/fuzz.log" | head -60 >&2
    find "$work/artifacts" -type f ! -name 'regression-*' -printf 'fuzz:   input %p\n' >&2
    failed+=("$t")
  fi
done

echo "fuzz: summary"
printf '  %s\n' "${summary[@]}"
if ((${#failed[@]})); then
  echo "fuzz: FAILED: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz: no crash, leak, timeout, OOM or sanitizer report"
