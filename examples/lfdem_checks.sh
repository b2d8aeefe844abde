#!/usr/bin/env bash
# Re-run the LF_DEM check cases of tests/data/lfdem with shearnet's LF_DEM front end.
# Usage: examples/lfdem_checks.sh [REFERENCE_DIR] [OUT_DIR]
set -euo pipefail
REF=${1:-"$(cd "$(dirname "$0")/.." && pwd)/tests/data/lfdem"}
OUT=${2:-runs/lfdem}
BIN=${SHEARNET:-.venv/bin/shearnet}
mkdir -p "$OUT"
C="$REF/lfdem-check"
# γ = 0 hydrodynamic stress of the N = 200 configuration (compare with gamma0-hydro/data_*.dat)
$BIN lfdem -r 1h "$C/D3N200VF0.45Bidi1.4_0.5Cubic_1.dat" "$C/gamma0-hydro/hydro_gamma0.txt" --out "$OUT/gamma0.h5" --overwrite --quiet
# rate-controlled repulsive regression, from the binary configuration
$BIN lfdem -r 0.2r "$C/D3N200VF0.45Bidi1.4_0.5Cubic_1.bin" "$C/repulsive.txt" --out "$OUT/repulsive_rate0.2r.h5" --overwrite --quiet
# stress-controlled repulsive regression
$BIN lfdem -s 5r "$C/D3N200VF0.45Bidi1.4_0.5Cubic_1.dat" "$C/repulsive_stress.txt" --out "$OUT/repulsive_stress5r.h5" --overwrite --quiet
# the paper's scene, critical load (long: about 1.5 strain units were stored by LF_DEM)
if [ "${LONG:-0}" = 1 ]; then
  N="$REF/lfdem-clm-N500"
  $BIN lfdem -r 0.1cl "$N/D3N500VF0.56Bidi1.4_0.5Cubic_1_.dat" "$N/clm_mu1.txt" --out "$OUT/clm_rate0.1cl.h5" --overwrite
fi
