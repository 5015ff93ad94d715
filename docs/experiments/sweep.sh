#!/bin/bash
# usage: TAG=name [env...] ./sweep.sh  -> runs SEEDS (default 0 1 2 3), 2 at a time, one JSON line
# per run in logs/TAG.SEED.json (overwritten), then a summary line
SEEDS=${SEEDS:-"0 1 2 3"}
mkdir -p logs
for s in $SEEDS; do
  SEED=$s python ${SCRIPT:-rollout.py} 2>/dev/null | tail -1 > logs/$TAG.$s.json &
  while [ $(jobs -r | wc -l) -ge 2 ]; do sleep 1; done
done
wait
python - "$TAG" <<'PY'
import json, sys, glob, numpy as np
tag = sys.argv[1]
rs = [json.load(open(f)) for f in sorted(glob.glob(f"logs/{tag}.*.json"))]
m = [r["metric"] for r in rs]; st = [r["steps_ok"] for r in rs]; ob = [r["objok"] for r in rs]
print(f"{tag}: median {np.median(m):.3g} ({' '.join(f'{x:.3g}' for x in m)}), steps {np.mean(st)*100:.1f}% ({' '.join(f'{x*100:.0f}' for x in st)}), objok {np.mean(ob)*100:.1f}%, t_med {np.median([r['t_med'] for r in rs if r['t_med'] is not None]) if any(r['t_med'] is not None for r in rs) else None}, base {[r['chosen_base'] for r in rs]}")
PY
