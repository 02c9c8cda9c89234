#!/usr/bin/env bash
# Vendors the JavaScript libraries that diagrams/view.py inlines into every result view
# (diagrams/vendor/): uPlot (the time-series plots) and d3-sankey with the parts of d3 it
# loads (the energy-flow layout).  Each comes from the npm registry by `npm pack` of a
# pinned version, and its LICENSE is copied beside it; the page embeds both.
# Run from anywhere: bash scripts/fetch_viewer_libs.sh (needs npm); commit what it writes.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dest="$here/diagrams/vendor"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# name@version  files to keep (from the package's folder)  stem of the copies
packages=(
  "uplot@1.6.32 dist/uPlot.iife.min.js,dist/uPlot.min.css uPlot"
  "d3-array@2.12.1 dist/d3-array.min.js d3-array"
  "d3-path@1.0.9 dist/d3-path.min.js d3-path"
  "d3-shape@1.3.7 dist/d3-shape.min.js d3-shape"
  "d3-sankey@0.12.3 dist/d3-sankey.min.js d3-sankey"
)
mkdir -p "$dest"
cd "$tmp"
for entry in "${packages[@]}"; do
  read -r spec files stem <<<"$entry"
  tgz=$(npm pack --silent "$spec")
  mkdir -p "$stem" && tar xzf "$tgz" -C "$stem"
  IFS=, read -r -a keep <<<"$files"
  for f in "${keep[@]}"; do cp "$stem/package/$f" "$dest/"; done
  cp "$stem/package/LICENSE" "$dest/$stem.LICENSE"
  echo "$spec" >>"$tmp/versions"
done
sort "$tmp/versions" >"$dest/VERSIONS"
echo "vendored into diagrams/vendor: $(tr '\n' ' ' <"$dest/VERSIONS")"
