OUT=${OUT:-/tmp/scale1}
mkdir -p $OUT  # run from the repository root, with its environment active
run() { fuzzy-gym train --algo ppo --env FuzzyNav-Random-v0 --on-top residual --scale 1.0 --timesteps 200000 --seed $1 --out $OUT/s$1 > $OUT/s$1.log 2>&1; }
(run 0; run 2; run 4) &
(run 1; run 3) &
wait
A=""; for s in 0 1 2 3 4; do A="$A --agent sb3:$OUT/s$s/model.zip"; done
fuzzy-gym evaluate --suite generated-100 $A --workers 2 --json $OUT/gen.json > $OUT/eval.log 2>&1
fuzzy-gym evaluate --suite traps --suite paper --suite clutter $A --workers 2 --json $OUT/held.json > $OUT/held.log 2>&1
echo done $(date) > $OUT/DONE
