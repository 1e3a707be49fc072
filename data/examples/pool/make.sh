#!/bin/sh
# Regenerates the SYNTHETIC pool example data in this folder with `caudal synthesize-pool`
# (see README.md). Deterministic: running it twice gives identical files.
#
#   cargo build --release && sh data/examples/pool/make.sh
#
# Uses $CAUDAL if set, else target/release/caudal of this repository. Runs from the
# repository root so that every run.toml names the robot by a relative path.
set -eu
root=$(cd "$(dirname "$0")/../../.." && pwd)
cd "$root"
caudal=${CAUDAL:-target/release/caudal}
out=data/examples/pool
robot=robots/tadpole-n3.toml
gait="--amplitude-deg 30 --frequency-hz 1.5 --phase-lag-deg 30"

rm -rf "$out/straight" "$out/turn" "$out/repeats" "$out/identify"

# Straight swimming, 10 s, Motive defaults (quaternions, mm, Y up); a 0.4 s tracking gap at 6 s.
"$caudal" synthesize-pool "$robot" --out "$out/straight" $gait --bias-deg 0 --duration-s 10 \
  --seed 1 --origin=-2.5,0.3,0 --gap 6.0:0.4 \
  --description "synthetic: straight swimming, A = 30 deg, f = 1.5 Hz, xi = 30 deg"

# Turning with a tail bias of 45 deg (radius ~2.5 m, ~13 deg/s: about a half circle in 16 s);
# Euler XYZ angles in degrees and metres, to exercise the importer.
"$caudal" synthesize-pool "$robot" --out "$out/turn" $gait --bias-deg 45 --duration-s 16 \
  --seed 2 --origin=-1.0,-1.5,90 --gap 9.0:0.3 --rotation euler-xyz --units m \
  --description "synthetic: turning, A = 30 deg, f = 1.5 Hz, xi = 30 deg, bias 45 deg"

# Three repeats of the straight run (other seeds and start poses, no load cell).
i=1
for start in "-2.5,0.3,0" "-2.5,-0.2,2" "-2.4,0.1,-3"; do
  "$caudal" synthesize-pool "$robot" --out "$out/repeats/run-$i" $gait --bias-deg 0 \
    --duration-s 10 --seed $((10 + i)) --origin="$start" --loadcell-rate-hz 0 \
    --description "synthetic: repeat $i of the straight run"
  i=$((i + 1))
done

# Thrust-rig takes for the fin identification (studies/identify-pool.toml), 6 s at 100 Hz,
# simulated with C_df = 1.6, C_mf = 0.12 (not the robot file's 2.0, 0.1). One take is Z-up in cm.
seed=21
for case in "20 1.0" "20 2.0" "40 1.0" "40 2.0"; do
  set -- $case
  extra=""
  if [ "$1 $2" = "40 2.0" ]; then extra="--up z --units cm"; fi
  "$caudal" synthesize-pool "$robot" --out "$out/identify/A$1_f$2" --thrust-rig \
    --amplitude-deg "$1" --frequency-hz "$2" --phase-lag-deg 90 --bias-deg 0 --duration-s 6 \
    --set fin.drag_coefficient=1.6,fin.added_mass_coefficient=0.12 \
    --tracking-rate-hz 100 --loadcell-rate-hz 0 --seed $seed $extra \
    --description "synthetic: thrust rig, A = $1 deg, f = $2 Hz, xi = 90 deg, C_df = 1.6, C_mf = 0.12"
  seed=$((seed + 1))
done
