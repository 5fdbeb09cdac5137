#!/usr/bin/env bash
# The report of the default example (cow -> bull) opens in headless Chromium: every file the page
# references exists, and the screenshot exists and is not blank. The Makefile's report also writes
# the textured OBJ export and the per-stage wall times (shown in the page's stages table); with a
# ground truth (cow -> cow, GT=identity) evaluate writes errors.txt, one value per source vertex,
# and the page shows its heat map; metrics.json and errors.txt are byte-identical across reruns.
# Skips (exit 0, "skip: ...") when Chromium or the example meshes are absent.
set -u
root="${XPARAM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}"
bin="${XPARAM_BIN_DIR:-$root/build/bin}"
src="$root/examples/data/cow.off"; tgt="$root/examples/data/bull.off"

chromium=""
for c in /usr/bin/chromium /usr/bin/chromium-browser; do
  if [ -x "$c" ]; then chromium="$c"; break; fi
done
[ -n "$chromium" ] || { echo "skip: chromium not installed (apt-get install chromium)"; exit 0; }
[ -f "$src" ] && [ -f "$tgt" ] || { echo "skip: examples not fetched"; exit 0; }
[ -x "$bin/xparam-report" ] || { echo "FAIL: $bin/xparam-report not built"; exit 1; }

t="$(mktemp -d)"
trap 'rm -rf "$t"' EXIT
out="$t/run"
# The pipeline and its evaluation, then the report (through the Makefile's report target when it
# has one, else directly).
if ! make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$out" BIN="$bin" \
    pipeline evaluate >"$t/make.log" 2>&1; then
  echo "FAIL: pipeline"; tail -20 "$t/make.log"; exit 1
fi
if grep -q 'report/index.html' "$root/Makefile.pipeline"; then
  make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$tgt" OUT="$out" BIN="$bin" \
    report >"$t/report.log" 2>&1 || { echo "FAIL: make report"; tail -20 "$t/report.log"; exit 1; }
else
  "$bin/xparam-report" -q --out-dir "$out/report" --source-mesh "$src" --target-mesh "$tgt" \
    --map "$out/map.json" --parts "$out/parts.json" --source-skel "$out/source.skel.json" \
    --target-skel "$out/target.skel.json" --match "$out/match.json" \
    --embedding "$out/embed.json" --partmap "$out/relaxed.json" --smoothed "$out/smoothed.json" \
    --metrics "$out/metrics.json" --export-obj "$out/source_textured.obj" \
    >"$t/report.log" 2>&1 || { echo "FAIL: xparam-report"; cat "$t/report.log"; exit 1; }
fi
page="$out/report/index.html"
[ -s "$page" ] || { echo "FAIL: $page not written"; exit 1; }

fail=0
# The textured export beside the page: per-corner texture coordinates, the MTL naming the PNG.
obj="$out/source_textured.obj"
if [ -s "$obj" ] && [ -s "$out/source_textured.mtl" ] && [ -s "$out/source_textured.png" ]; then
  grep -qx 'map_Kd source_textured.png' "$out/source_textured.mtl" \
    || { echo "FAIL: source_textured.mtl does not map_Kd source_textured.png"; fail=1; }
  grep -qx 'mtllib source_textured.mtl' "$obj" \
    || { echo "FAIL: source_textured.obj does not name its mtllib"; fail=1; }
  nf=$(grep -c '^f ' "$obj"); nvt=$(grep -c '^vt ' "$obj"); nv=$(grep -c '^v ' "$obj")
  [ "$nvt" = $((3 * nf)) ] || { echo "FAIL: source_textured.obj: $nvt vt for $nf faces (expected one per corner)"; fail=1; }
  [ "$nv" = "$(sed -n 2p "$src" | awk '{print $1}')" ] || { echo "FAIL: source_textured.obj: $nv vertices, not the source's"; fail=1; }
  grep -m1 '^f ' "$obj" | grep -qE '^f [0-9]+/[0-9]+ [0-9]+/[0-9]+ [0-9]+/[0-9]+$' \
    || { echo "FAIL: source_textured.obj faces are not 'f v/vt v/vt v/vt'"; fail=1; }
else
  echo "FAIL: make report did not write source_textured.obj + .mtl + .png"; fail=1
fi
# Wall times: one file per stage, each shown in the page's stages table.
for s in skeletonize-source skeletonize-target skelmatch segment embed relax smooth reproject evaluate report; do
  f="$out/.timings/$s.txt"
  [ -s "$f" ] && grep -v '^#' "$f" | grep -qE '^[0-9]+\.[0-9]+$' \
    || { echo "FAIL: no wall time in $f"; fail=1; }
done
grep -q 'id="timings"' "$page" || { echo "FAIL: the page has no timing table"; fail=1; }
ntimed=$(grep -oE '<td class="n">[0-9]+\.[0-9]{2} s</td></tr>' "$page" | wc -l)
[ "$ntimed" -ge 9 ] || { echo "FAIL: the stages table shows $ntimed wall times, expected 9"; fail=1; }
grep -q '9 of 9 stages timed' "$page" || { echo "FAIL: the page does not count 9 of 9 stages timed"; fail=1; }
grep -q 'id="errors"' "$page" && { echo "FAIL: error heat map without a ground truth"; fail=1; }
[ -e "$out/errors.txt" ] && { echo "FAIL: errors.txt written without a ground truth"; fail=1; }
n=0
for ref in $(grep -oE '(src|href)="[^"#][^"]*"' "$page" | sed -E 's/^(src|href)="//; s/"$//'); do
  case "$ref" in http:*|https:*) continue ;; esac
  n=$((n+1))
  if [ -e "$out/report/$ref" ]; then :; else echo "FAIL: the page references a missing file: $ref"; fail=1; fi
done
[ "$n" -ge 5 ] || { echo "FAIL: the page references only $n files"; fail=1; }
for s in checker flips skeletons parts disks metrics texture stages; do
  grep -q "id=\"$s\"" "$page" || { echo "FAIL: section $s missing"; fail=1; }
done

# With a ground truth: cow -> cow, GT=identity.
gout="$t/gt"
if make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$src" OUT="$gout" BIN="$bin" GT=identity \
    report >"$t/gt.log" 2>&1; then
  gpage="$gout/report/index.html"
  nsrc="$(sed -n 2p "$src" | awk '{print $1}')"
  if [ -s "$gout/errors.txt" ]; then
    nval=$(grep -vc '^#' "$gout/errors.txt")
    [ "$nval" = "$nsrc" ] || { echo "FAIL: errors.txt has $nval values for $nsrc source vertices"; fail=1; }
    grep -vq '^#' "$gout/errors.txt" && ! grep -v '^#' "$gout/errors.txt" | grep -qvE '^([0-9.e+-]+|nan)$' \
      || { echo "FAIL: errors.txt has lines that are neither numbers nor nan"; fail=1; }
    grep -qi 'distance' "$gout/errors.txt" || { echo "FAIL: errors.txt header does not say what the values are"; fail=1; }
  else
    echo "FAIL: make evaluate GT=identity did not write errors.txt"; fail=1
  fi
  grep -q 'id="errors"' "$gpage" || { echo "FAIL: no error heat map section with GT=identity"; fail=1; }
  grep -q 'src="errors.png"' "$gpage" || { echo "FAIL: the page does not show errors.png with GT=identity"; fail=1; }
  [ -s "$gout/report/errors.png" ] || { echo "FAIL: errors.png not written"; fail=1; }
  grep -q 'ground-truth error per source vertex' "$gpage" \
    || { echo "FAIL: the heat map caption does not quote errors.txt's header"; fail=1; }
  grep -q 'id="timings"' "$gpage" || { echo "FAIL: no timing table with GT=identity"; fail=1; }
  # Re-running evaluate (its input touched) gives the same bytes.
  cp "$gout/metrics.json" "$t/metrics.a"; cp "$gout/errors.txt" "$t/errors.a" 2>/dev/null
  touch "$gout/map.json"
  make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$src" OUT="$gout" BIN="$bin" GT=identity \
    evaluate >"$t/gt2.log" 2>&1 || { echo "FAIL: evaluate rerun"; tail -5 "$t/gt2.log"; fail=1; }
  [ "$gout/metrics.json" -nt "$t/metrics.a" ] || { echo "FAIL: touching map.json did not re-run evaluate"; fail=1; }
  cmp -s "$t/metrics.a" "$gout/metrics.json" || { echo "FAIL: metrics.json differs between reruns"; fail=1; }
  cmp -s "$t/errors.a" "$gout/errors.txt" || { echo "FAIL: errors.txt differs between reruns"; fail=1; }
  # Dropping GT re-runs evaluate without errors.txt.
  make -s -f "$root/Makefile.pipeline" SRC="$src" TGT="$src" OUT="$gout" BIN="$bin" \
    evaluate >"$t/gt3.log" 2>&1 || { echo "FAIL: evaluate without GT"; tail -5 "$t/gt3.log"; fail=1; }
  [ -e "$gout/errors.txt" ] && { echo "FAIL: a stale errors.txt is left after evaluate without GT"; fail=1; }
  grep -q '"ground_truth"' "$gout/metrics.json" && { echo "FAIL: dropping GT did not re-run evaluate"; fail=1; }
else
  echo "FAIL: make report GT=identity (cow -> cow)"; tail -20 "$t/gt.log"; fail=1
fi

profile="$(mktemp -d)"
timeout 180 "$chromium" --headless --no-sandbox --disable-gpu --disable-background-networking \
  --disable-component-update --disable-sync --no-first-run --user-data-dir="$profile" \
  --screenshot="$t/shot.png" --window-size=1200,3000 "file://$page" >"$t/chromium.log" 2>&1
rm -rf "$profile"
if [ ! -s "$t/shot.png" ]; then
  echo "FAIL: no screenshot"; tail -20 "$t/chromium.log"; exit 1
fi
# Not blank: decode the PNG (zlib + scanline filters) and require many pixels that differ from
# the most common colour (the page background), and many distinct colours.
python3 - "$t/shot.png" <<'EOF' || fail=1
import struct, sys, zlib
data = open(sys.argv[1], 'rb').read()
assert data[:8] == b'\x89PNG\r\n\x1a\n', 'not a PNG'
pos, idat, w, h, ctype = 8, b'', 0, 0, 0
while pos < len(data):
    n, kind = struct.unpack('>I4s', data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    if kind == b'IHDR':
        w, h, depth, ctype = struct.unpack('>IIBB', body[:10])
        assert depth == 8, 'unexpected bit depth'
    elif kind == b'IDAT':
        idat += body
    pos += 12 + n
bpp = {2: 3, 6: 4}.get(ctype)
assert bpp, 'unexpected colour type %d' % ctype
raw = zlib.decompress(idat)
stride = w * bpp
prev = bytearray(stride)
counts = {}
for y in range(h):
    f = raw[y * (stride + 1)]
    line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
    for i in range(stride):
        a = line[i - bpp] if i >= bpp else 0
        b = prev[i]
        c = prev[i - bpp] if i >= bpp else 0
        if f == 1: line[i] = (line[i] + a) & 255
        elif f == 2: line[i] = (line[i] + b) & 255
        elif f == 3: line[i] = (line[i] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    prev = line
    if y % 2 == 0:
        for x in range(0, w, 2):
            px = bytes(line[x * bpp:x * bpp + 3])
            counts[px] = counts.get(px, 0) + 1
total = sum(counts.values())
background = max(counts.values())
other = 1.0 - background / total
print('screenshot %dx%d: %.1f%% non-background pixels, %d colours' % (w, h, 100 * other, len(counts)))
if other < 0.05 or len(counts) < 64:
    print('FAIL: the screenshot looks blank')
    sys.exit(1)
EOF
[ $fail = 0 ] && echo "ok: report loads in chromium, $n referenced files exist"
[ $fail = 0 ]
