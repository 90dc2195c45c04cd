#!/bin/bash
# Locomotion-stage GPU run: trains (or resumes) the gpu preset of each robot named in ROBOTS for
# at most MAX_MIN minutes in all, so the command ends inside the device's 10-minute limit; the run
# directories live under RUNS (carry it to the next command to resume). Usage on the device
# machine, after the wheel install line:
#   ROBOTS="go2 b2" MAX_MIN=8 PER_ROBOT_MIN=3.5 CARRIED=$PWD/runs/gpu bash benchmarks/gpu_locomotion.sh
# (CARRIED: a folder of loco-ROBOT.tgz from an earlier command's $OUT, to resume those runs)
# MAX_MIN must fit the device time left as well as the 10 minutes: the device stops a command at
# whichever comes first. So that a command stopped early still brings its run back, every
# SNAPSHOT_S seconds (default 60) $OUT/loco-ROBOT.tgz is replaced by the run's config, metrics
# and latest complete checkpoint, which CARRIED resumes from. PRESET (default gpu) and a
# machine without nvidia-smi let the script be tried on a CPU with the test preset.
# Room: the tree (29.5 MB since the records of 2026-12-24 session 31) and the wheels of
# fetch-wheels.sh but pyopengl's (35.6 MB) pass the device's 64 MiB (67.1 MB) with 1.9 MB to
# spare; training never imports OpenGL, so pyopengl's wheel (3.2 MB) stays out of .whl.
set -euo pipefail
export PYTHONUNBUFFERED=1
OUT=${OUT:-/tmp/out}
RUNS=${RUNS:-/tmp/runs}
MAX_MIN=${MAX_MIN:-8}
t0=$(date +%s)
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>&1 | tee "$OUT/device.txt" || true
mkdir -p "$RUNS"

pack() {  # pack NAME TAR_ARGS...: $OUT/NAME replaced whole, never left half-written
  tar czf "$OUT/$1.part" "${@:2}" && mv "$OUT/$1.part" "$OUT/$1"
}

snapshot() {  # the run's config, metrics and latest complete checkpoint (Orbax renames a
  # checkpoint to its bare step number once it is written; finished ones are never changed)
  local run="$RUNS/loco-$1" stage="$RUNS/.snapshot" latest
  latest=$(ls "$run/checkpoints" 2>/dev/null | grep -E '^[0-9]+$' | sort -n | tail -1) || return 0
  rm -rf "$stage" && mkdir -p "$stage/loco-$1/checkpoints"
  cp -al "$run/checkpoints/$latest" "$stage/loco-$1/checkpoints/" &&
    cp "$run"/*.json* "$stage/loco-$1/" && pack "loco-$1.tgz" -C "$stage" "loco-$1"
}

for robot in $ROBOTS; do  # a run carried in from an earlier command resumes
  if [ -f "${CARRIED:-/nonexistent}/loco-$robot.tgz" ]; then tar xzf "$CARRIED/loco-$robot.tgz" -C "$RUNS"; fi
done
for robot in $ROBOTS; do
  left=$(python3 -c "print(round(min(${PER_ROBOT_MIN:-99}, $MAX_MIN - ($(date +%s) - $t0) / 60 - 0.7), 2))")
  echo "$robot: $left minutes left" | tee -a "$OUT/train_locomotion.log"
  (while sleep "${SNAPSHOT_S:-60}"; do snapshot "$robot" 2>/dev/null || true; done) &
  snapshots=$!
  lovon train locomotion --preset "${PRESET:-gpu}" --robot "$robot" --out "$RUNS/loco-$robot" \
    --max-minutes "$left" ${EXTRA_SET:-} 2>&1 | tee -a "$OUT/train_locomotion.log" || true
  kill "$snapshots" 2>/dev/null || true
  wait "$snapshots" 2>/dev/null || true
  # the whole run, its policy too: one file per run, as $OUT keeps only files two folders down
  pack "loco-$robot.tgz" --exclude=tb -C "$RUNS" "loco-$robot" || true
done
