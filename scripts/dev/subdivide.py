#!/usr/bin/python3
"""Developer tool: 1->4 midpoint subdivision of a triangle mesh in OFF format, optionally
followed by Loop-style smoothing, to make large benchmark meshes (e.g. tosca horse0 19k ->
77k vertices, david0 53k -> 210k).

usage: subdivide.py IN.off OUT.off [--levels N] [--smooth]

Every level splits each triangle into four at its edge midpoints (one new vertex per edge,
shared by both faces of the edge). With --smooth, each level is followed by one Loop-style
smoothing pass (Loop's vertex and edge masks applied to the subdivided connectivity: an old
vertex of valence n moves to (1 - n beta) v + beta sum(neighbours), beta = 3 / (8 n) for n > 3
and 3/16 for n = 3; an edge vertex to 3/8 (a + b) + 1/8 (c + d) from the coarse mesh; boundary
vertices and boundary edge midpoints use the 1D masks 3/4, 1/8, 1/8 and 1/2, 1/2).

Deterministic: the new vertices are numbered in order of first appearance of their edge
(faces in input order, edges (0,1), (1,2), (2,0)), the output is written with repr-exact
formatting ("%.17g"), and nothing depends on hashing or randomness. Faces keep their
orientation; the face of corner k of input face f and the middle face are emitted in order,
so input face f becomes faces 4f .. 4f + 3. The mesh is read as is (no repair): a mesh with
non-manifold edges or degenerate faces is subdivided all the same; edges with more than two
faces are treated as boundary edges by --smooth.
Needs numpy (/usr/bin/python3 has it).
"""
import argparse
import sys

import numpy as np


def read_off(path):
    with open(path) as f:
        tokens = []
        for line in f:
            line = line.split('#', 1)[0]
            tokens.extend(line.split())
    if not tokens:
        raise SystemExit(f"subdivide: {path}: empty file")
    i = 0
    head = tokens[0]
    if head.upper().startswith('OFF'):
        rest = head[3:]
        i = 1
        if rest:  # "OFF3 ..." style glued headers are not supported
            raise SystemExit(f"subdivide: {path}: unsupported OFF header {head!r}")
    nv, nf = int(tokens[i]), int(tokens[i + 1])
    i += 3
    V = np.array(tokens[i:i + 3 * nv], dtype=np.float64).reshape(nv, 3)
    i += 3 * nv
    F = np.empty((nf, 3), dtype=np.int64)
    for f in range(nf):
        k = int(tokens[i])
        if k != 3:
            raise SystemExit(f"subdivide: {path}: face {f} has {k} vertices (triangles only)")
        F[f] = [int(tokens[i + 1]), int(tokens[i + 2]), int(tokens[i + 3])]
        i += 4
    if F.size and (F.min() < 0 or F.max() >= nv):
        raise SystemExit(f"subdivide: {path}: face index out of range")
    return V, F


def write_off(path, V, F):
    with open(path, 'w') as f:
        f.write("OFF\n%d %d 0\n" % (len(V), len(F)))
        np.savetxt(f, V, fmt="%.17g")
        np.savetxt(f, np.column_stack([np.full(len(F), 3), F]), fmt="%d")


def subdivide_once(V, F, smooth):
    nv, nf = len(V), len(F)
    # Directed edges in face order (0,1), (1,2), (2,0); the opposite corner of each.
    a = F[:, [0, 1, 2]].reshape(-1)
    b = F[:, [1, 2, 0]].reshape(-1)
    c = F[:, [2, 0, 1]].reshape(-1)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * nv + hi
    # Edge ids by first appearance (deterministic): unique keys, ordered by first index.
    uniq, first, inverse, counts = np.unique(key, return_index=True, return_inverse=True,
                                             return_counts=True)
    order = np.argsort(first, kind='stable')
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    edge_of = rank[inverse.reshape(-1)]  # per directed edge (3 nf): edge id by first appearance
    ne = len(uniq)
    e_lo = np.empty(ne, dtype=np.int64)
    e_hi = np.empty(ne, dtype=np.int64)
    e_lo[edge_of] = lo
    e_hi[edge_of] = hi
    e_count = np.empty(ne, dtype=np.int64)
    e_count[rank] = counts
    interior = e_count == 2

    mid = 0.5 * (V[e_lo] + V[e_hi])
    newV = np.vstack([V, mid])
    if smooth:
        # Edge points: 3/8 (a + b) + 1/8 (c + d) on interior edges (c, d the opposite corners).
        opp_sum = np.zeros((ne, 3))
        np.add.at(opp_sum, edge_of, V[c])
        ep = mid.copy()
        ep[interior] = 0.375 * (V[e_lo[interior]] + V[e_hi[interior]]) + 0.125 * opp_sum[interior]
        # Vertex points. Boundary vertices (on an edge that is not interior): 3/4 v + 1/8 each
        # boundary neighbour; interior ones: Loop's beta mask over the one-ring.
        bnd_edges = ~interior
        on_bnd = np.zeros(nv, dtype=bool)
        on_bnd[e_lo[bnd_edges]] = True
        on_bnd[e_hi[bnd_edges]] = True
        ring_sum = np.zeros((nv, 3))
        valence = np.zeros(nv, dtype=np.int64)
        np.add.at(ring_sum, e_lo, V[e_hi])
        np.add.at(ring_sum, e_hi, V[e_lo])
        np.add.at(valence, e_lo, 1)
        np.add.at(valence, e_hi, 1)
        bsum = np.zeros((nv, 3))
        bcount = np.zeros(nv, dtype=np.int64)
        np.add.at(bsum, e_lo[bnd_edges], V[e_hi[bnd_edges]])
        np.add.at(bsum, e_hi[bnd_edges], V[e_lo[bnd_edges]])
        np.add.at(bcount, e_lo[bnd_edges], 1)
        np.add.at(bcount, e_hi[bnd_edges], 1)
        n = np.maximum(valence, 1).astype(np.float64)
        beta = np.where(valence > 3, 3.0 / (8.0 * n), 3.0 / 16.0)
        vp = (1.0 - n * beta)[:, None] * V + beta[:, None] * ring_sum
        regular_bnd = on_bnd & (bcount == 2)
        vp[regular_bnd] = 0.75 * V[regular_bnd] + 0.125 * bsum[regular_bnd]
        # Irregular boundary vertices (corners of non-manifold fans) and isolated ones stay.
        keep = (on_bnd & (bcount != 2)) | (valence == 0)
        vp[keep] = V[keep]
        newV = np.vstack([vp, ep])

    m = nv + edge_of.reshape(nf, 3)  # m[:,0] = mid(0,1), m[:,1] = mid(1,2), m[:,2] = mid(2,0)
    newF = np.empty((nf, 4, 3), dtype=np.int64)
    newF[:, 0] = np.column_stack([F[:, 0], m[:, 0], m[:, 2]])
    newF[:, 1] = np.column_stack([m[:, 0], F[:, 1], m[:, 1]])
    newF[:, 2] = np.column_stack([m[:, 2], m[:, 1], F[:, 2]])
    newF[:, 3] = np.column_stack([m[:, 0], m[:, 1], m[:, 2]])
    return newV, newF.reshape(-1, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--levels", type=int, default=1, help="subdivision levels (default 1)")
    ap.add_argument("--smooth", action="store_true",
                    help="one Loop-style smoothing pass after every level")
    args = ap.parse_args()
    if args.levels < 0:
        raise SystemExit("subdivide: --levels must be >= 0")
    V, F = read_off(args.input)
    for _ in range(args.levels):
        V, F = subdivide_once(V, F, args.smooth)
    write_off(args.output, V, F)
    print(f"subdivide: {args.input}: -> {len(V)} vertices, {len(F)} faces -> {args.output}",
          file=sys.stderr)


if __name__ == "__main__":
    main()
