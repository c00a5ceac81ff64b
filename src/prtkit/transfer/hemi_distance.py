"""Squared distance from a point to a triangle, for the far pass of :mod:`.hemi_raster` (numba-compilable).

The closest point is found by the Voronoi regions of the triangle's corners, edges and face (Ericson,
*Real-Time Collision Detection*, 2005, section 5.1.5), with + - * / only.

>>> point_triangle_d2(0.0, 3.0, 0.0, -1.0, 0.0, -1.0, 1.0, 0.0, -1.0, 0.0, 0.0, 1.0)  # above the face
9.0
>>> point_triangle_d2(3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # beyond corner b
4.0
"""

from __future__ import annotations


def point_triangle_d2(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz) -> float:
    """|p - q|^2 for q the point of triangle (a, b, c) nearest p (scalars, so that numba compiles it)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    if nx * nx + ny * ny + nz * nz == 0.0:  # no area (a sliver finish_mesh keeps): the nearest of its edges
        best = -1.0
        for e in range(3):
            if e == 0:
                ox, oy, oz, ex, ey, ez = ax, ay, az, abx, aby, abz
            elif e == 1:
                ox, oy, oz, ex, ey, ez = ax, ay, az, acx, acy, acz
            else:
                ox, oy, oz, ex, ey, ez = bx, by, bz, cx - bx, cy - by, cz - bz
            ee = ex * ex + ey * ey + ez * ez
            t = ((px - ox) * ex + (py - oy) * ey + (pz - oz) * ez) / ee if ee > 0.0 else 0.0
            t = min(max(t, 0.0), 1.0)
            fx, fy, fz = px - (ox + t * ex), py - (oy + t * ey), pz - (oz + t * ez)
            d = fx * fx + fy * fy + fz * fz
            if best < 0.0 or d < best:
                best = d
        return best
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:  # corner a
        qx, qy, qz = ax, ay, az
    else:
        bpx, bpy, bpz = px - bx, py - by, pz - bz
        d3 = abx * bpx + aby * bpy + abz * bpz
        d4 = acx * bpx + acy * bpy + acz * bpz
        cpx, cpy, cpz = px - cx, py - cy, pz - cz
        d5 = abx * cpx + aby * cpy + abz * cpz
        d6 = acx * cpx + acy * cpy + acz * cpz
        vc = d1 * d4 - d3 * d2
        vb = d5 * d2 - d1 * d6
        va = d3 * d6 - d5 * d4
        if d3 >= 0.0 and d4 <= d3:  # corner b
            qx, qy, qz = bx, by, bz
        elif d6 >= 0.0 and d5 <= d6:  # corner c
            qx, qy, qz = cx, cy, cz
        elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:  # edge ab
            den = d1 - d3  # |ab|^2: 0 when a and b coincide (a sliver kept by finish_mesh)
            t = d1 / den if den > 0.0 else 0.0
            qx, qy, qz = ax + t * abx, ay + t * aby, az + t * abz
        elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:  # edge ac
            den = d2 - d6  # |ac|^2
            t = d2 / den if den > 0.0 else 0.0
            qx, qy, qz = ax + t * acx, ay + t * acy, az + t * acz
        elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:  # edge bc
            den = (d4 - d3) + (d5 - d6)  # |bc|^2
            t = (d4 - d3) / den if den > 0.0 else 0.0
            qx, qy, qz = bx + t * (cx - bx), by + t * (cy - by), bz + t * (cz - bz)
        else:  # the face (a degenerate triangle has no inside: its corners were nearest)
            s = va + vb + vc
            v = vb / s
            w = vc / s
            qx, qy, qz = ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w
    dx, dy, dz = px - qx, py - qy, pz - qz
    return dx * dx + dy * dy + dz * dz


__all__ = ["point_triangle_d2"]
