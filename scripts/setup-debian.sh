#!/usr/bin/env bash
# Install the Debian 12 packages that the tests and the QGIS plugin need:
# QGIS 3.22 with its Python, and the scientific stack that QGIS's Python uses.
# python3-sklearn is here because esda (pip-installed into .venv-debian, see
# the Makefile) needs scikit-learn, and pip must not replace apt packages.
# The exact versions these give are pinned in constraints/debian12.txt.
# Idempotent: packages already present are skipped quickly by apt.
set -euo pipefail
packages=(
  python3-venv python3-pip
  python3-numpy python3-scipy python3-shapely python3-geopandas python3-rasterio
  python3-pyproj python3-fiona python3-pandas python3-libpysal python3-matplotlib
  python3-yaml python3-pytest python3-hypothesis
  python3-sklearn python3-dask python3-distributed
  qgis python3-qgis qgis-providers
  chromium  # headless browser check of the HTML hotspot report
  xvfb      # X server for the QGIS desktop test (tests/plugin/test_desktop_gui.py)
)
# `setup-debian.sh --venv-only`: just what `python3 -m venv` needs (for the
# PyPI venv on a fresh Debian machine, without pulling in QGIS).
if [ "${1:-}" = "--venv-only" ]; then
  packages=(python3-venv)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "setup-debian: all ${#packages[@]} Debian packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "setup-debian: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
