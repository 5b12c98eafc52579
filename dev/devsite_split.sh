#!/usr/bin/env bash
# Re-split the packages that ../shared/device/prepare.sh packed into .devsite/part1..2 (~52 MiB
# each) into N smaller parts (default 3, ~36 MiB), so that each GPU call carries one part plus the
# working tree (checkpoints, docs/results) inside the 64 MiB a call may carry. Rewrites
# .devsite/stage.sh so that the last part (N) unpacks everything:
#   bash ../shared/device/prepare.sh && bash dev/devsite_split.sh [N]
#   then one `run` per part K=1..N, carry [".devsite/partK", ".devsite/stage.sh"] (+ ".devcache" with
#   the last), command `bash .devsite/stage.sh K` (the last: `... && export PYTHONPATH=/tmp/site:$PWD && ...`)
set -euo pipefail
n=${1:-3}
cd "$(git rev-parse --show-toplevel)"
[ -d .devsite/part1 ] || { echo "no .devsite/part1: run bash ../shared/device/prepare.sh first"; exit 2; }
tmp=$(mktemp -d)
cat .devsite/part*/part.* > "$tmp/site.tar.xz"
size=$(stat -c %s "$tmp/site.tar.xz")
chunk=$(( (size + n - 1) / n ))
rm -rf .devsite/part*
(cd "$tmp" && split -b "$chunk" -d -a 1 site.tar.xz part.)
k=0
for p in "$tmp"/part.*; do k=$((k+1)); mkdir -p ".devsite/part$k"; mv "$p" ".devsite/part$k/"; done
rm -rf "$tmp"
cat > .devsite/stage.sh <<STAGE
#!/usr/bin/env bash
# stage.sh K: keep part K on the GPU machine; the last part ($k) unpacks all into /tmp/site.
set -e
mkdir -p /tmp/devsite && cp .devsite/part\$1/part.* /tmp/devsite/
if [ "\$1" = "$k" ]; then
  mkdir -p /tmp/site && cat /tmp/devsite/part.* | xz -d | tar x -C /tmp/site
  echo "staged: /tmp/site ready (export PYTHONPATH=/tmp/site)"
else
  echo "staged part \$1 of $k"
fi
STAGE
chmod +x .devsite/stage.sh
du -sh .devsite/part* | sed 's/^/  /'
echo "split into $k parts; .devsite/stage.sh $k unpacks"
