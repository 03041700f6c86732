#!/bin/sh
# One libFuzzer target for TANDEM_FUZZ_SECONDS (default 5) on a copy of its
# seed corpus (CTest runs it: every fuzz target is a test labelled "fuzz");
# one line when nothing is found, the fuzzer's last lines when something is.
# $1: the fuzz target, $2: its seed corpus
exe="$1"; corpus="$2"; secs="${TANDEM_FUZZ_SECONDS:-5}"
work=$(mktemp -d)
cp -r "$corpus/." "$work/"
log="$work.log"
if "$exe" -max_total_time="$secs" -max_len=4096 -print_final_stats=1 -artifact_prefix="$work/" "$work" \
     > "$log" 2>&1; then
  n=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | awk '{print $2}')
  echo "$(basename "$exe"): $n executions in $secs s, nothing found"
  rc=0
else
  echo "$(basename "$exe") FOUND something; its last lines:"
  tail -n 30 "$log"
  rc=1
fi
rm -rf "$work" "$log"
exit $rc
