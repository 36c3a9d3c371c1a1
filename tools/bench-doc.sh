#!/usr/bin/env bash
# `make bench`: runs both benchmarks and writes docs/PERFORMANCE.md, one current table with
# the date, commit and machine it was measured on (older tables are in git's history of the
# file). The page is written to a temporary file and moved into place, so an interrupted run
# leaves the previous page. `SETUP=1 make bench` also times the README's two set-up commands
# in a fresh clone of HEAD (an empty target/ and cache: tens of minutes); without it the
# page keeps its previous set-up section.
set -euo pipefail
cd "$(dirname "$0")/.."
out=docs/PERFORMANCE.md
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cargo bench --profile dev --bench kernels | tee "$work/kernels.txt"
cargo bench --profile dev --bench model | tee "$work/model.txt"
setup_section() {
  if [ "${SETUP:-0}" = 1 ]; then
    git clone -q . "$work/clone"
    local t0 t1 t2
    t0=$(date +%s)
    (cd "$work/clone" && make test >/dev/null 2>&1)
    t1=$(date +%s)
    (cd "$work/clone" && make all >/dev/null 2>&1)
    t2=$(date +%s)
    echo "Measured $(date -u +%Y-%m-%d) in a fresh clone of $(git rev-parse --short HEAD) (empty target/ and cache):"
    echo
    echo "- \`make test\` (compiles the whole dependency tree, then every test): $(( (t1 - t0) / 60 )) min $(( (t1 - t0) % 60 )) s"
    echo "- \`make all\` (every figure of the default preset from an empty cache): $(( (t2 - t1) / 60 )) min $(( (t2 - t1) % 60 )) s"
  elif [ -f "$out" ]; then
    sed -n '/^<!-- setup -->$/,/^<!-- \/setup -->$/p' "$out" | sed '1d;$d'
  fi
}
setup=$(setup_section)
commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- src benches Cargo.toml Cargo.lock || commit="$commit (with uncommitted changes)"
cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
mem=$(awk '/MemTotal/ {printf "%.0f", $2 / 1048576}' /proc/meminfo)
{
  echo "# Performance"
  echo
  echo "Measured by \`make bench\` on $(date -u +%Y-%m-%d), commit $commit, on $(nproc) cores of"
  echo "$cpu with $mem GiB of memory. Absolute timings on a shared machine swing 2-3x"
  echo "with load; the ratios against a baseline timed in the same process are what carries over."
  echo
  echo "## Set-up (the README's two commands)"
  echo
  echo "<!-- setup -->"
  echo "$setup"
  echo "<!-- /setup -->"
  echo
  cat docs/performance-intro.md
  echo
  echo "## The simulator (\`benches/model.rs\`)"
  echo
  echo '```'
  grep -v '^\s*\(Finished\|Running\|Compiling\)' "$work/model.txt"
  echo '```'
  echo
  echo "## Analyses, experiment and pipeline kernels (\`benches/kernels.rs\`, divan)"
  echo
  echo '```'
  grep -v '^\s*\(Finished\|Running\|Compiling\)' "$work/kernels.txt"
  echo '```'
} > "$work/PERFORMANCE.md"
mv "$work/PERFORMANCE.md" "$out"
echo "wrote $out"
