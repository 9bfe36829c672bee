#!/usr/bin/env python3
"""The field along z that the dipoles beyond the cutoff make at each sphere of a frame, against
alignment.mean_field's uniform B_mf = mu0 (1/3 - N_z) M_z (docs/RESULTS.md part 3): the mean
over the spheres, and the mean in four regions (inner: at least r_c from the side walls and
from the floor and the bed's top; side: near a side wall only; floor/top: near those only;
edge: near both). Frames are the extended XYZ files of `magalign export frames RUN --format
extxyz`; spheres of d = 1 um with the Table 1 moment; H_D is the bed height of the prism in d
(summary.json's bed_height_d of the packing).

    python3 scripts/studies/part3/far_field.py H_D FRAME.xyz LABEL [FRAME.xyz LABEL]...
"""
import math
import sys

D = 1e-6
RC = 2.5 * D
M_S = 148.6 * 7500  # A/m
MOMENT = M_S * math.pi / 6 * D**3


def prism_demag_z(a, b, c):
    """Aharoni, J. Appl. Phys. 83, 3432 (1998), eq. (1), half sides; as core/mean_field.hpp."""
    r, rab, rbc, rac = math.sqrt(a * a + b * b + c * c), math.hypot(a, b), math.hypot(b, c), math.hypot(a, c)
    ln = lambda rr, u, rest: math.log(rest) - 2 * math.log(rr + u)
    t = ((b * b - c * c) / (2 * b * c) * ln(r, a, b * b + c * c) + (a * a - c * c) / (2 * a * c) * ln(r, b, a * a + c * c)
         - b / (2 * c) * ln(rab, a, b * b) - a / (2 * c) * ln(rab, b, a * a)
         + c / (2 * a) * ln(rbc, b, c * c) + c / (2 * b) * ln(rac, a, c * c) + 2 * math.atan2(a * b, c * r)
         + (a**3 + b**3 - 2 * c**3) / (3 * a * b * c) + (a * a + b * b - 2 * c * c) / (3 * a * b * c) * r
         + c / (a * b) * (rac + rbc) - (rab**3 + rbc**3 + rac**3) / (3 * a * b * c))
    return t / math.pi


def read_frame(path):
    lines = open(path).read().split("\n")
    n = int(lines[0])
    side = float(lines[1].split('Lattice="')[1].split()[0])
    spheres = []
    for line in lines[2:2 + n]:
        f = line.split()
        spheres.append((float(f[1]), float(f[2]), float(f[3])) + tuple(MOMENT * float(v) for v in f[5:8]))
    return side, spheres


def analyse(path, label, height):
    side, sph = read_frame(path)
    n = len(sph)
    nz = prism_demag_z(side / 2, side / 2, height / 2)
    mz = sum(s[5] for s in sph) / (side * side * height)
    b_mf = 4e-7 * math.pi * (1 / 3 - nz) * mz
    far = [0.0] * n
    for i in range(n):
        xi, yi, zi, mi = sph[i][0], sph[i][1], sph[i][2], sph[i][3:]
        for j in range(i + 1, n):
            rx, ry, rz = xi - sph[j][0], yi - sph[j][1], zi - sph[j][2]
            r2 = rx * rx + ry * ry + rz * rz
            if r2 <= RC * RC:
                continue
            mj = sph[j][3:]
            k = 1e-7 / (r2 * math.sqrt(r2))
            far[i] += k * (3 * (rx * mj[0] + ry * mj[1] + rz * mj[2]) * rz / r2 - mj[2])
            far[j] += k * (3 * (rx * mi[0] + ry * mi[1] + rz * mi[2]) * rz / r2 - mi[2])

    def region(s):
        wall = min(s[0], side - s[0], s[1], side - s[1]) >= RC
        ends = min(s[2], height - s[2]) >= RC
        return {(True, True): "inner", (False, True): "side", (True, False): "floor/top"}.get((wall, ends), "edge")

    groups = {}
    for i, s in enumerate(sph):
        groups.setdefault(region(s), []).append(far[i])
    mean = lambda v: sum(v) / len(v)
    print(f"{label}: N_z {nz:.4f}, M_z/M_s {mz / M_S:.3f}, B_mf,z {b_mf * 1e3:+.1f} mT; beyond r_c: mean "
          f"{mean(far) * 1e3:+.1f} mT; " + ", ".join(f"{k} ({len(v)}) {mean(v) * 1e3:+.1f}" for k, v in sorted(groups.items())))


if __name__ == "__main__":
    h = float(sys.argv[1]) * D
    for frame, name in zip(sys.argv[2::2], sys.argv[3::2]):
        analyse(frame, name, h)
