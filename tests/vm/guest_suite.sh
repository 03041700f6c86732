#!/bin/sh
# Runs inside the vcan VM (or natively where the kernel has vcan): the HIL
# scenarios over socketcan:vcan0, with a candump capture of the transport run.
# $1: output folder (writable), $2: noise seed
set -u
OUT="$1"; SEED="$2"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
HIL="$ROOT/build/hil/tandem_hil"
PY="${TANDEM_VENV:-$ROOT/.venv}/bin/python"
[ -x "$PY" ] || PY=python3
"$PY" "$ROOT/tools/vcan_vm.py" up vcan0 > "$OUT/vcan_up.txt" 2>&1; echo $? > "$OUT/vcan_up.rc"
candump -L vcan0 > "$OUT/transport.candump.log" &
CD=$!
sleep 0.5
"$HIL" run "$ROOT/hil/scenarios/transport.scn" --bus socketcan:vcan0 --seed "$SEED" --quiet \
   --log "$OUT/transport.lcm" --report "$OUT/transport.json" > "$OUT/transport.out" 2>&1
echo $? > "$OUT/transport.rc"
sleep 0.5
kill $CD
for s in step-force drop; do
  "$HIL" run "$ROOT/hil/scenarios/$s.scn" --bus socketcan:vcan0 --seed "$SEED" --quiet \
     --log "$OUT/$s.lcm" --report "$OUT/$s.json" > "$OUT/$s.out" 2>&1
  echo $? > "$OUT/$s.rc"
done
