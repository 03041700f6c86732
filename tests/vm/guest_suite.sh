#!/bin/sh
# Runs inside the vcan VM (or natively where the kernel has vcan): the HIL
# scenarios over socketcan:vcan0, with a candump capture of the transport run,
# and an identify run (on the testbed that $OUT/identify.args sets) captured for
# the calibration.
# $1: output folder (writable), $2: noise seed
set -u
OUT="$1"; SEED="$2"
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
HIL="$ROOT/build/hil/tandem_hil"
PY="${TANDEM_VENV:-$ROOT/.venv}/bin/python"
[ -x "$PY" ] || PY=python3
export PYTHONPATH="$ROOT/tools${PYTHONPATH:+:$PYTHONPATH}"  # the tools' package for that fallback too
"$PY" -m tandem_tools vcan up vcan0 > "$OUT/vcan_up.txt" 2>&1; echo $? > "$OUT/vcan_up.rc"
# a large receive buffer: a loaded machine must not lose frames to the capture
candump -r 8388608 -L vcan0 > "$OUT/transport.candump.log" &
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
# a controller the HIL did not start: another process on vcan0, run with --controller external (the same
# seed as the spawned step-force run above: the same DRIVE_CMD bytes are due)
"$ROOT/build/firmware/tandem_fw_float" --bus socketcan:vcan0 &
FW=$!
"$HIL" run "$ROOT/hil/scenarios/step-force.scn" --controller external --bus socketcan:vcan0 --seed "$SEED" --quiet \
   --log "$OUT/external.lcm" --report "$OUT/external.json" > "$OUT/external.out" 2>&1
echo $? > "$OUT/external.rc"
kill $FW; wait $FW 2>/dev/null
# real time on vcan0: the HIL the SYNC master on the guest's wall clock (its report's per-cycle timing, a
# measurement for BENCHMARKS.md: the guest is emulated, TCG, and its timing says so)
"$HIL" run "$ROOT/hil/scenarios/transport.scn" --bus socketcan:vcan0 --seed "$SEED" --quiet --realtime \
   --report "$OUT/realtime.json" > "$OUT/realtime.out" 2>&1
echo $? > "$OUT/realtime.rc"
# the identify run as a bench records it: candump on the bus, nothing else
if [ -f "$OUT/identify.args" ]; then
  candump -r 8388608 -L vcan0 > "$OUT/identify.candump.log" &
  CD=$!
  sleep 0.5
  # shellcheck disable=SC2046  # one --set KEY=VALUE per word
  "$HIL" run "$ROOT/hil/scenarios/identify.scn" --bus socketcan:vcan0 --seed "$SEED" --quiet \
     $(cat "$OUT/identify.args") --report "$OUT/identify.json" > "$OUT/identify.out" 2>&1
  echo $? > "$OUT/identify.rc"
  sleep 0.5
  kill $CD
fi
# python-can's logger on vcan0 while a run goes on
"$PY" -m can.logger -i socketcan -c vcan0 -f "$OUT/pycan.log" > /dev/null 2>&1 &
LG=$!
sleep 2
"$HIL" run "$ROOT/hil/scenarios/grasp.scn" --bus socketcan:vcan0 --seed "$SEED" --quiet \
   --report "$OUT/grasp.json" > "$OUT/grasp.out" 2>&1
sleep 1
kill -INT $LG; sleep 1
# canplayer feeds the transport capture's plant-side frames to a fresh firmware
# process on vcan0; candump records the commands it answers with
"$PY" -m tandem_tools log params --format firmware "$OUT/transport.lcm" > "$OUT/fw.params"
# (the run's session: the HIL derives it from the seed, and the host commands' MACs cover it)
candump -r 8388608 -L vcan0,200:7FF,7E8:7FF > "$OUT/replay.cmds.log" &
CD=$!
"$ROOT/build/firmware/tandem_fw_float" --bus socketcan:vcan0 --params "$OUT/fw.params" \
  --session "$("$HIL" session --seed "$SEED")" &
FW=$!
# both listening before the replay starts (a fixed sleep was not enough on a loaded host, and a firmware
# that missed the first SYNCs answered every later one otherwise): the firmware answers a UDS read of its
# build (22 F1 81, which changes nothing), and candump has recorded the answer
i=0
until grep -q " 7E8#" "$OUT/replay.cmds.log" 2>/dev/null || [ $i -ge 240 ]; do
  cansend vcan0 7E0#0322F181; sleep 0.5; i=$((i + 1))
done
grep -v -E ' (200|300|580|581|701|709)#' "$OUT/transport.candump.log" > "$OUT/plant_only.log"
canplayer -I "$OUT/plant_only.log" vcan0=vcan0
echo $? > "$OUT/canplayer.rc"
sleep 1
kill $CD $FW
# flashing on vcan0: the host bootloader on a flash file ($OUT/flash.bin), ./tandem flash's tool on
# SocketCAN (the kernel's ISO-TP socket where the guest has it); candump records every UDS frame
IMG="$ROOT/build-g474-float/tandem_fw_g474.bin"
BOOT="$ROOT/build/firmware/tandem_boot"
FLASH="$PY -m tandem_tools flash"
boot_on() {  # $1: log name, then extra bootloader options
  log="$1"; shift
  "$BOOT" --flash "$OUT/flash.bin" --bus socketcan:vcan0 "$@" --app "$ROOT/build/firmware/tandem_fw_fixed" \
    --bus socketcan:vcan0 2> "$OUT/$log.log" &
  BT=$!
  sleep 0.5
}
flash() {  # $1: case name, then tool options
  name="$1"; shift
  $FLASH "$IMG" --bus socketcan:vcan0 --timeout 1 --json "$OUT/flash_$name.json" --no-restore "$@" \
    > "$OUT/flash_$name.out" 2>&1
  echo $? > "$OUT/flash_$name.rc"
}
if [ -f "$IMG" ]; then
  "$PY" -c "import socket; socket.socket(socket.AF_CAN, socket.SOCK_DGRAM, socket.CAN_ISOTP)" \
    > "$OUT/isotp.txt" 2>&1; echo $? > "$OUT/isotp.rc"
  candump -r 8388608 -L vcan0,7E0:7F0 > "$OUT/flash.candump.log" &
  CD=$!
  boot_on boot_empty
  flash good
  sleep 0.5
  kill $CD
  flash flip --inject flip-bit:777
  kill $BT; wait $BT 2>/dev/null
  boot_on boot_after_flip
  flash good_after_flip
  flash cut --inject stop-after-blocks:2
  kill $BT; wait $BT 2>/dev/null
  boot_on boot_after_cut
  flash good_after_cut
  kill $BT; wait $BT 2>/dev/null
  rm -f "$OUT/flash.bin"
  boot_on boot_dies --die-after-frames 1500  # the power goes in the middle of the download
  flash power_cut --retries 0
  wait $BT 2>/dev/null
  boot_on boot_after_power_cut
  flash good_after_power_cut
  kill $BT; wait $BT 2>/dev/null
  # a bus that loses frames both ways (tandem_boot --loss N in 1000), through the kernel's ISO-TP socket:
  # 0.5 % completes, sending again what was lost; 40 % fails in one line within the deadline
  boot_on boot_lossy --flash "$OUT/flash_lossy.bin" --loss 5  # a flash file of its own (the last --flash)
  flash lossy --timeout 0.5 --retries 8 --deadline 200
  kill $BT; wait $BT 2>/dev/null
  boot_on boot_lossier --flash "$OUT/flash_lossier.bin" --loss 400
  start=$(date +%s)
  flash lossier --timeout 0.5 --deadline 15
  echo $(( $(date +%s) - start )) > "$OUT/flash_lossier.seconds"
  kill $BT; wait $BT 2>/dev/null
fi
exit 0
