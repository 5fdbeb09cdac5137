#!/usr/bin/python3
"""Developer diagnosis: where are the flipped triangles of a map? Classifies each flipped source
face by the smooth status of its vertices and by whether its part-map images (relaxed.json) are
already flipped. usage: flipdiag.py OUTDIR SOURCE_MESH"""
import json, sys, os
import numpy as np

def read_off(p):
    t = [l.split('#')[0].split() for l in open(p)]
    t = [x for x in t if x]
    i = 1 if t[0][0] == 'OFF' else 0
    if t[0][0].startswith('OFF') and len(t[0]) > 1: i = 0; t[0] = t[0][1:]
    nv, nf = int(t[i][0]), int(t[i][1])
    V = np.array([[float(a) for a in r[:3]] for r in t[i+1:i+1+nv]])
    F = np.array([[int(a) for a in r[1:4]] for r in t[i+1+nv:i+1+nv+nf]])
    return V, F

out, srcp = sys.argv[1], sys.argv[2]
V, F = read_off(srcp)
TV, TF = read_off(out + '/target.off')
m = json.load(open(os.environ.get('MAP', out + '/map.json')))
P = np.array(m['position']); tf = np.array(m['target_face'])
sm = json.load(open(out + '/smoothed.json'))
status = sm['status']
tn = np.cross(TV[TF[:, 1]] - TV[TF[:, 0]], TV[TF[:, 2]] - TV[TF[:, 0]])
def flipped(Pm, tfaces):
    n = np.cross(Pm[F[:, 1]] - Pm[F[:, 0]], Pm[F[:, 2]] - Pm[F[:, 0]])
    ref = tn[tfaces[F[:, 0]]] + tn[tfaces[F[:, 1]]] + tn[tfaces[F[:, 2]]]
    return (n * ref).sum(1) < 0
fl = flipped(P, tf)
print('flipped faces (approx):', fl.sum())
from collections import Counter
c = Counter()
for f in np.nonzero(fl)[0]:
    c[tuple(sorted(set(status[v] for v in F[f])))] += 1
print('by smooth status of vertices:', dict(c))
# per-part partmap flips
r = json.load(open(out + '/relaxed.json'))
for p in r['parts']:
    vs = p['vertices']; idx = {v: i for i, v in enumerate(vs)}
    pts = np.array(p['point']); tfs = np.array(p['target_face'])
    cnt = 0; tot = 0
    for f in F:
        if all(v in idx for v in f):
            tot += 1
            a, b, cc = (pts[idx[v]] for v in f)
            n = np.cross(b - a, cc - a)
            ref = sum(tn[tfs[idx[v]]] for v in f)
            cnt += n @ ref < 0
    print('part', p['id'], 'faces', tot, 'flipped in part map', cnt, 'outside', sum(p['outside']))
# geometry of flipped faces
el = np.linalg.norm(TV[TF[:, 1]] - TV[TF[:, 0]], axis=1).mean()
print('target mean edge', el)
for f in np.nonzero(fl)[0][:25]:
    a, b, cc = P[F[f]]
    n = np.cross(b - a, cc - a); area = np.linalg.norm(n) / 2
    ref = tn[tf[F[f]]].sum(0)
    cos = n @ ref / (np.linalg.norm(n) * np.linalg.norm(ref) + 1e-30)
    e = max(np.linalg.norm(b - a), np.linalg.norm(cc - b), np.linalg.norm(a - cc))
    sa = np.linalg.norm(np.cross(V[F[f][1]] - V[F[f][0]], V[F[f][2]] - V[F[f][0]])) / 2
    print(f'face {f} cos {cos:+.2f} maxedge/el {e/el:.2f} area ratio {area/sa:.3f} tfaces {len(set(tf[F[f]]))} status {[status[v] for v in F[f]]}')
col = np.full((len(V), 3), 200)
for f in np.nonzero(fl)[0]:
    col[F[f]] = [230, 20, 20]
with open(out + '/flips.off', 'w') as o:
    o.write(f'COFF\n{len(V)} {len(F)} 0\n')
    for p, c in zip(V, col): o.write(f'{p[0]} {p[1]} {p[2]} {c[0]} {c[1]} {c[2]} 255\n')
    for f in F: o.write(f'3 {f[0]} {f[1]} {f[2]}\n')
import os
if os.path.exists(out + '/target.perm') and len(sys.argv) > 3 and sys.argv[3] == 'identity':
    perm = np.array([int(l) for l in open(out + '/target.perm') if l.strip()])
    diag = np.linalg.norm(TV.max(0) - TV.min(0))
    err = np.linalg.norm(P - TV[perm], axis=1) / diag
    fv = np.unique(F[np.nonzero(fl)[0]].ravel())
    print('euclid err / diag: all mean %.4f, flipped-face vertices mean %.4f max %.4f' % (err.mean(), err[fv].mean(), err[fv].max()))
    for f in np.nonzero(fl)[0][:10]:
        print(' face', f, 'vertex errs', np.round(err[F[f]], 4))
