#!/bin/bash
# Screenshot of a preset's report (headless Chromium) and the record of the report it shows:
# report.png beside report.html, and report.png.json with the SHA-256 of that report.html
# (`episcale report --check` fails when the two part).
set -euo pipefail
dir=${1:?usage: tools/report-shot.sh FIGURES_DIR}
html="$dir/report.html"
[ -f "$html" ] || { echo "tools/report-shot.sh: $html does not exist (run episcale report first)" >&2; exit 2; }
command -v chromium >/dev/null || { echo "tools/report-shot.sh: chromium is not installed (apt-get install chromium)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
chromium --headless --no-sandbox --disable-gpu --hide-scrollbars --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --user-data-dir="$tmp/profile" \
  --screenshot="$tmp/report.png" --window-size=1200,2000 "file://$(realpath "$html")" 2>/dev/null
mv "$tmp/report.png" "$dir/report.png"
printf '{\n  "report_sha256": "%s"\n}\n' "$(sha256sum "$html" | cut -d' ' -f1)" > "$dir/report.png.json"
echo "screenshot: $dir/report.png"
