#!/usr/bin/env bash
# One GPU session on the device machine, in phases (run from the repo root, after
#   bash .devsite/stage.sh 1 / bash .devsite/stage.sh 2):
#   bash dev/gpu_session.sh bench-train MIN   benchmarks, then a background training run of MIN minutes
#   bash dev/gpu_session.sh finish SEC        wait up to SEC s for the training to end, then evaluate + play
# Everything worth keeping is copied to $OUT (at most 8 files of 16 MiB).
set -uo pipefail
# MUJOCO_GL stays unset: the GPU host has no libEGL, and MUJOCO_GL=egl makes `import mujoco` fail
# there; dhim/eval/render.py probes for a working offscreen GL itself (none: no video).
export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1
unset MUJOCO_GL PYOPENGL_PLATFORM
[ -d /tmp/site/warp ] || { echo "not staged"; exit 3; }
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
[ -f .devcache/warpcache.tar.xz ] && { mkdir -p ~/.cache/warp; tar xJf .devcache/warpcache.tar.xz -C ~/.cache/warp; }
FAST=(cone=pyramidal impratio=1.0 foot_condim=3 iterations=15 ls_iterations=10)
FAST_HYDRA=(task.sim.cone=pyramidal task.sim.impratio=1.0 task.sim.foot_condim=3 task.sim.iterations=15 task.sim.ls_iterations=10)
T0=$(date +%s); el() { echo $(( $(date +%s) - T0 )); }
B=(python scripts/bench.py --steps 100 --warmup 20)
case "$1" in
bench)  # everything issue 7 asks, most important first; then a short training at scale
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/card.txt"
  timeout 200 "${B[@]}" --num-envs 4096 --terrain curriculum --mode physics --sim "${FAST[@]}" 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  timeout 120 "${B[@]}" --num-envs 4096 --terrain curriculum --mode env policy --sim "${FAST[@]}" 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  timeout 150 "${B[@]}" --num-envs 4096 --terrain curriculum --mode physics env 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  timeout 100 "${B[@]}" --num-envs 4096 --terrain curriculum --mode ppo --iterations 2 --sim "${FAST[@]}" 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  echo "[t=$(el)s] core benches done"
  timeout 100 "${B[@]}" --num-envs 1024 8192 --terrain curriculum plane --mode physics --sim "${FAST[@]}" 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  echo "[t=$(el)s] scaling done"
  left=$(( ${2:-540} - $(el) - 40 ))
  if [ "$left" -gt 60 ]; then
    timeout "$left" python scripts/train.py task=lunar_pronk num_envs=4096 max_iterations=5000 time_limit_min=$(( (left - 45) / 60 )) \
        save_interval=25 "${FAST_HYDRA[@]}" hydra.run.dir=/tmp/train > /tmp/train.log 2>&1
    tail -n 4 /tmp/train.log; cp /tmp/train.log "$OUT/train_log.txt"
    last=$(ls -t /tmp/train/model_*.pt 2>/dev/null | head -1); [ -n "$last" ] && cp "$last" "$OUT/"
  fi
  ;;
bench-train)
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/card.txt"
  timeout 240 python scripts/bench.py --num-envs 4096 --terrain curriculum plane --mode physics --steps 100 --sim "${FAST[@]}" 2>&1 | grep '^{' | tee -a "$OUT/bench.jsonl"
  echo "[t=$(el)s] physics bench done"
  timeout 150 python scripts/bench.py --num-envs 4096 --terrain curriculum --mode env policy ppo --steps 100 --iterations 2 --sim "${FAST[@]}" 2>&1 | grep '^{\|Error' | tee -a "$OUT/bench.jsonl"
  echo "[t=$(el)s] env bench done; starting training for $2 min"
  setsid nohup python scripts/train.py task=lunar_pronk num_envs=4096 max_iterations=5000 time_limit_min="$2" \
      save_interval=50 "${FAST_HYDRA[@]}" hydra.run.dir=/tmp/train > /tmp/train.log 2>&1 < /dev/null &
  # the kernel cache for later sessions (split to fit the 16 MiB per-file limit)
  (cd ~/.cache/warp && tar cf - . | xz -2 -T4 > /tmp/warpcache.tar.xz)
  sz=$(stat -c %s /tmp/warpcache.tar.xz); echo "warp cache: $sz bytes"
  [ "$sz" -lt 62000000 ] && split -b 15M -d -a 1 /tmp/warpcache.tar.xz "$OUT/warpcache.part."
  while [ "$(el)" -lt "${3:-560}" ]; do sleep 10; done
  tail -n 5 /tmp/train.log; grep -c '^it ' /tmp/train.log
  cp /tmp/train.log "$OUT/train_log_1.txt"
  last=$(ls -t /tmp/train/model_*.pt 2>/dev/null | head -1); [ -n "$last" ] && cp "$last" "$OUT/"
  ;;
finish)
  while pgrep -f scripts/train.py > /dev/null && [ "$(el)" -lt "$2" ]; do sleep 10; done
  pkill -TERM -f scripts/train.py; sleep 20
  tail -n 3 /tmp/train.log; cp /tmp/train.log "$OUT/train_log.txt"
  last=$(ls -t /tmp/train/model_*.pt | head -1); echo "last checkpoint $last"
  cp "$last" "$OUT/"; (cd /tmp/train && tar cf "$OUT/tb_events.tar" events.out.tfevents.* config.yaml)
  echo "[t=$(el)s] evaluating"
  timeout 240 python scripts/evaluate.py --checkpoint "$last" --labels ours --episodes 30 --device cuda --out "$OUT/eval" 2>&1 | grep -v '^ \|^)\|Model' | tail -40
  timeout 120 python scripts/play.py --checkpoint "$last" --steps 500 --num-envs 16 --terrain mare_plains --speed 0.5 --device cuda --out "$OUT/play" 2>&1 | grep '\[play\]\|Error'
  tar cf "$OUT/eval_play.tar" -C "$OUT" eval play 2>/dev/null; rm -rf "$OUT/eval" "$OUT/play"
  ls -la "$OUT"
  ;;
esac
