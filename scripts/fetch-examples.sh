#!/usr/bin/env bash
# Fetches the example meshes from Debian's libcgal-demo package (data only; CGAL is not linked)
# into examples/data/ and verifies them. Idempotent: does nothing when all meshes are present.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
dest="$root/examples/data"
meshes=(cow bull camel triceratops diplodocus homer man)
mkdir -p "$dest"
have_all=1
for m in "${meshes[@]}"; do [ -s "$dest/$m.off" ] || have_all=0; done
if [ $have_all = 0 ]; then
  tmp="$(mktemp -d)"
  trap 'rm -rf "$tmp"' EXIT
  ( cd "$tmp"
    if ! apt-get download libcgal-demo >/dev/null 2>&1; then
      apt-get update -qq >/dev/null 2>&1 || true
      apt-get download libcgal-demo >/dev/null
    fi
    dpkg-deb -x libcgal-demo_*.deb pkg
    tar -xzf pkg/usr/share/doc/libcgal-dev/data.tar.gz )
  for m in "${meshes[@]}"; do
    f="$(find "$tmp" -path '*/meshes/*' -name "$m.off" | head -n 1)"
    if [ -z "$f" ]; then echo "fetch-examples: error: $m.off not found in libcgal-demo" >&2; exit 1; fi
    cp "$f" "$dest/$m.off.tmp" && mv "$dest/$m.off.tmp" "$dest/$m.off"
  done
fi
# Verify: the OFF header and vertex/face counts match what the examples expect.
while read -r name nv nf; do
  [ -z "$name" ] && continue
  got="$(awk 'BEGIN{h=0} /^[ \t]*#/ {next} NF==0 {next} { if (h==0) { if ($1 ~ /OFF$/ && NF==1) {h=1; next} else if ($1 ~ /OFF$/) { print $2, $3; exit } else { print "bad"; exit } } else { print $1, $2; exit } }' "$dest/$name.off")"
  if [ "$got" != "$nv $nf" ]; then
    echo "fetch-examples: error: $dest/$name.off: expected $nv vertices and $nf faces, found '$got'" >&2; exit 1
  fi
done < "$root/examples/meshes.txt"
echo "fetch-examples: ${#meshes[@]} meshes ready in examples/data/"
