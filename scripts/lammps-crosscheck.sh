#!/usr/bin/env bash
# Cross-check of the contact law against LAMMPS gran/hertz/history (apt-get install lammps):
# the same two-sphere impacts in both codes, at the same dt, and the figures side by side.
#   bash scripts/lammps-crosscheck.sh        (after scripts/build.sh)
set -euo pipefail
cd "$(dirname "$0")/.."
command -v lmp >/dev/null || { echo "needs LAMMPS: apt-get install lammps" >&2; exit 2; }
ours=${TWO_BODY:-build/bench/two_body}
kn=109950000000; kt=73300000000   # 0.733 E and 2/3 of it, E = 150 GPa (Table 1)
dt=1e-11
printf "| case | vn, vt (m/s) | gamma_n | mu | code | contact steps | vx1 after | vy1 after | wz1 after (rad/s) |\n"
printf "|---|---|---|---|---|---|---|---|---|\n"
while read -r name vn vt gn mu steps; do
  gt=$(awk -v g="$gn" 'BEGIN { printf "%.17g", g * 2 / 7 }')
  out=$(lmp -in scripts/lammps/in.collide -log none -echo none -var vn "$vn" -var vt "$vt" -var kn "$kn" \
        -var kt "$kt" -var gn "$gn" -var gt "$gt" -var mu "$mu" -var dt "$dt" -var nsteps "$steps")
  lcontact=$(echo "$out" | awk '$1 ~ /^[0-9]+$/ && NF == 3 && $1 > 0 && $2 < 1e-6 { n++ } END { print n + 0 }')
  read -r _ lvx _ lvy _ lwz < <(echo "$out" | sed -n 's/^RESULT //p')
  read -r _ ocontact _ _ _ ovx _ ovy _ owz < <("$ours" "$vn" "$vt" "$gn" "$mu" "$dt" "$steps")
  printf "| %s | %s, %s | %s | %s | LAMMPS | %s | %.6f | %.6f | %.5e |\n" "$name" "$vn" "$vt" "$gn" "$mu" "$lcontact" "$lvx" "$lvy" "$lwz"
  printf "| | | | | magalign | %s | %.6f | %.6f | %.5e |\n" "$ocontact" "$ovx" "$ovy" "$owz"
done <<'CASES'
head-on 1.0 0 5e7 0.3 4000
head-on,damped 1.0 0 2e15 0.3 4000
oblique,sticks 1.0 0.5 5e7 0.3 4000
oblique,slow 0.1 0.05 5e7 0.3 30000
oblique,slides 1.0 2.0 5e7 0.3 4000
CASES
