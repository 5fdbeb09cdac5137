#!/usr/bin/env python3
"""Shuffle a mesh's vertex and face order and apply a random rigid motion and uniform scale.

Seeded and deterministic, so vertex order cannot leak the answer to a correspondence method
while the ground truth can follow the permutation.

usage: shuffle_mesh.py IN.off OUT.off --seed K [--perm-out PERM.txt] [--no-motion]
  Writes OUT.off and, with --perm-out, one line per ORIGINAL vertex i: its new index.
  Remap ground truth with remap_vts() semantics: new_id = perm[old_id].
usage: shuffle_mesh.py --remap-vts PERM.txt IN.vts OUT.vts
  Rewrites a 1-based vertex list through the permutation.
"""
import math
import random
import sys


def read_off(path):
    tokens = []
    with open(path) as f:
        for line in f:
            line = line.split('#', 1)[0]
            tokens.extend(line.split())
    if not tokens or not tokens[0].endswith('OFF'):
        sys.exit(f"shuffle_mesh: error: {path}: not an OFF file")
    nv, nf = int(tokens[1]), int(tokens[2])
    pos = 4
    verts = []
    for _ in range(nv):
        verts.append([float(t) for t in tokens[pos:pos + 3]])
        pos += 3
    faces = []
    for _ in range(nf):
        n = int(tokens[pos])
        faces.append([int(t) for t in tokens[pos + 1:pos + 1 + n]])
        pos += 1 + n
    return verts, faces


def read_obj(path):
    verts, faces = [], []
    with open(path) as f:
        for line in f:
            p = line.split()
            if not p:
                continue
            if p[0] == 'v':
                verts.append([float(x) for x in p[1:4]])
            elif p[0] == 'f':
                faces.append([int(x.split('/')[0]) - 1 for x in p[1:]])
    return verts, faces


def random_rotation(rng):
    # Uniform random unit quaternion (Shoemake).
    u1, u2, u3 = rng.random(), rng.random(), rng.random()
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    x, y, z, w = (a * math.sin(2 * math.pi * u2), a * math.cos(2 * math.pi * u2),
                  b * math.sin(2 * math.pi * u3), b * math.cos(2 * math.pi * u3))
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def main(argv):
    if len(argv) >= 1 and argv[0] == '--remap-vts':
        perm = [int(l) for l in open(argv[1]) if l.strip()]
        out = [str(perm[int(l) - 1] + 1) for l in open(argv[2]) if l.strip()]
        with open(argv[3], 'w') as f:
            f.write('\n'.join(out) + '\n')
        return
    if len(argv) < 2:
        sys.exit(__doc__)
    src, dst = argv[0], argv[1]
    seed, perm_out, motion = 1, None, True
    i = 2
    while i < len(argv):
        if argv[i] == '--seed':
            seed = int(argv[i + 1]); i += 2
        elif argv[i] == '--perm-out':
            perm_out = argv[i + 1]; i += 2
        elif argv[i] == '--no-motion':
            motion = False; i += 1
        else:
            sys.exit(f"shuffle_mesh: error: unknown argument {argv[i]}")
    verts, faces = read_obj(src) if src.lower().endswith('.obj') else read_off(src)
    rng = random.Random(seed)
    order = list(range(len(verts)))      # new index -> old index
    rng.shuffle(order)
    perm = [0] * len(verts)              # old index -> new index
    for new, old in enumerate(order):
        perm[old] = new
    faces = [[perm[v] for v in f] for f in faces]
    rng.shuffle(faces)
    # Rotate each face's corner list (keeps orientation).
    faces = [f[k:] + f[:k] for f in faces for k in [rng.randrange(len(f))]]
    R = random_rotation(rng) if motion else [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    s = rng.uniform(0.5, 2.0) if motion else 1.0
    t = [rng.uniform(-1, 1) for _ in range(3)] if motion else [0, 0, 0]
    out = []
    for new in range(len(verts)):
        p = verts[order[new]]
        q = [s * sum(R[r][c] * p[c] for c in range(3)) + t[r] for r in range(3)]
        out.append(q)
    tmp = dst + '.tmp'
    with open(tmp, 'w') as f:
        f.write(f"OFF\n{len(out)} {len(faces)} 0\n")
        for q in out:
            f.write(f"{q[0]:.17g} {q[1]:.17g} {q[2]:.17g}\n")
        for fc in faces:
            f.write(f"{len(fc)} " + ' '.join(map(str, fc)) + "\n")
    import os
    os.replace(tmp, dst)
    if perm_out:
        with open(perm_out, 'w') as f:
            f.write('\n'.join(map(str, perm)) + '\n')


if __name__ == '__main__':
    main(sys.argv[1:])
