"""2-D compressible Reynolds equation on one groove pitch: the finite-groove cross-check of
narrow groove theory (not used by the film tables).

SI units: radii and gaps [m], angles [rad], pressures [Pa absolute], force [N], mass flow
[kg/s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import TWO_PI, FaceGeometry, OperatingPoint
from .solve import solve_film

__all__ = ["Reynolds2DSolution", "solve_reynolds_2d"]

@dataclass(frozen=True)
class Reynolds2DSolution:
    """Steady 2-D compressible Reynolds solution on one groove pitch (see ``solve_reynolds_2d``).

    ``p_pa`` has shape (n_r, n_theta) on cell centres ``r_m`` x ``theta_rad``; force and leakage
    are for the whole face (all grooves). ``leakage_outer_kg_s`` is the mass flow entering at r2
    (equal to ``leakage_kg_s`` leaving at r1 for a converged, conservative solution).
    """

    gap_m: float
    n_grooves: int
    r_m: np.ndarray
    theta_rad: np.ndarray
    h_m: np.ndarray
    p_pa: np.ndarray
    opening_force_n: float
    leakage_kg_s: float
    leakage_outer_kg_s: float
    newton_iterations: int


def _spiral_gap(
    geom: FaceGeometry, gap_m: float, n_g: int, r: np.ndarray, th: np.ndarray, sub: int
) -> np.ndarray:
    """Cell gaps with groove coverage sampled on sub x sub points per cell (area-weighted
    arithmetic mixture of groove and land gap inside a partly covered cell)."""
    dr = r[1] - r[0]
    dth = th[1] - th[0]
    pitch = TWO_PI / n_g
    offs = (np.arange(sub) + 0.5) / sub - 0.5
    rr = r[:, None, None, None] + dr * offs[None, None, :, None]
    tt = th[None, :, None, None] + dth * offs[None, None, None, :]
    depth = np.zeros(rr.shape)
    for b in geom.bands:
        inside = (rr >= b.r_inner_m) & (rr < b.r_outer_m)
        # logarithmic spiral at angle b from the circumferential direction; for inward pumping
        # (flat face moving in +theta relative to the grooves) theta decreases along r
        sgn = -1.0 if b.pumps_inward else 1.0
        phase = np.mod(tt - sgn * np.log(rr / b.r_outer_m) / math.tan(b.angle_rad), pitch)
        groove = inside & (phase < b.groove_fraction * pitch)
        depth = np.where(groove, b.depth_m, depth)
    return gap_m + depth.mean(axis=(2, 3))


def solve_reynolds_2d(
    geom: FaceGeometry,
    op: OperatingPoint,
    gap_m: float,
    *,
    n_grooves: int | None = None,
    n_r: int = 120,
    n_theta: int = 120,
    subsample: int = 4,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> Reynolds2DSolution:
    """Steady isothermal compressible Reynolds equation on one groove pitch (cross-check of NGT).

    ``div(-p h^3/(12 mu) grad p + p h U/2) = 0`` in the frame of the grooved face, U = w r in
    +theta, actual logarithmic-spiral grooves (``n_grooves``, default the geometry's), periodic
    in theta over one pitch 2 pi / n_grooves, p = p_outer at r2 and p_inner at r1. Finite
    volumes on a uniform (r, theta) grid; each face flux treats the two half cells as a series
    pair (the discrete analogue of NGT's across-groove averages), solved by Newton's method on p
    with a sparse Jacobian, started from the NGT profile. Not used by the film tables.
    """
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    n_g = int(geom.n_grooves if n_grooves is None else n_grooves)
    if n_g < 1:
        raise ValueError("the 2-D solver needs n_grooves >= 1")
    mu = op.viscosity_pa_s
    r1, r2 = geom.r_inner_m, geom.r_outer_m
    p1, p2 = float(op.p_inner_pa), float(op.p_outer_pa)
    dr = (r2 - r1) / n_r
    r = r1 + (np.arange(n_r) + 0.5) * dr
    pitch = TWO_PI / n_g
    dth = pitch / n_theta
    th = (np.arange(n_theta) + 0.5) * dth
    h = _spiral_gap(geom, float(gap_m), n_g, r, th, int(subsample))
    w = float(op.speed_rad_s)
    idx = np.arange(n_r * n_theta).reshape(n_r, n_theta)

    # radial interior faces between row i and i+1 (i = 0..n_r-2)
    c_in = h[:-1] ** 3 / (12.0 * mu * 0.5 * dr)
    c_out = h[1:] ** 3 / (12.0 * mu * 0.5 * dr)
    cs_r = c_in * c_out / (c_in + c_out)
    rf = (r[:-1] + 0.5 * dr)[:, None] * dth  # face length
    # boundary faces
    cb_in = h[0] ** 3 / (12.0 * mu * 0.5 * dr)
    cb_out = h[-1] ** 3 / (12.0 * mu * 0.5 * dr)
    lf_in = r1 * dth
    lf_out = r2 * dth
    # circumferential faces between column j and j+1 (periodic)
    hl = h
    hr_ = np.roll(h, -1, axis=1)
    arc = r[:, None] * 0.5 * dth
    cl = hl**3 / (12.0 * mu * arc)
    cr = hr_**3 / (12.0 * mu * arc)
    cs_t = cl * cr / (cl + cr)
    hbar = (cr * hl + cl * hr_) / (cl + cr)
    wl = cl / (cl + cr)
    wr = cr / (cl + cr)
    u_face = w * r[:, None]
    poff = u_face * (hl - hr_) / (2.0 * (cl + cr))

    # initial guess: NGT profile
    sol = solve_film(geom, op, float(gap_m))
    p = np.repeat(np.interp(r, sol.r_m, sol.p_pa)[:, None], n_theta, axis=1)

    def residual_and_jacobian(p):
        res = np.zeros((n_r, n_theta))
        rows, cols, vals = [], [], []

        def add(rw, cl_, v):
            rows.append(rw.ravel())
            cols.append(cl_.ravel())
            vals.append(np.broadcast_to(v, rw.shape).ravel())

        # radial interior: outward mass flux G (x R T) through face, length rf
        gr = -cs_r * 0.5 * (p[1:] ** 2 - p[:-1] ** 2) * rf
        res[:-1] += gr  # leaves the inner cell outwards
        res[1:] -= gr
        dg_dpo = -cs_r * p[1:] * rf
        dg_dpi = cs_r * p[:-1] * rf
        ii, oo = idx[:-1], idx[1:]
        add(ii, oo, dg_dpo)
        add(ii, ii, dg_dpi)
        add(oo, oo, -dg_dpo)
        add(oo, ii, -dg_dpi)
        # boundary r1: outward flux from the boundary into cell 0 counted as leaving via r1
        g1 = -cb_in * 0.5 * (p[0] ** 2 - p1**2) * lf_in  # outward at r1 (into domain)
        res[0] -= g1
        add(idx[0], idx[0], cb_in * p[0] * lf_in)
        g2 = -cb_out * 0.5 * (p2**2 - p[-1] ** 2) * lf_out  # outward at r2
        res[-1] += g2
        add(idx[-1], idx[-1], cb_out * p[-1] * lf_out)
        # circumferential faces
        pr = np.roll(p, -1, axis=1)
        pf = wl * p + wr * pr + poff
        gt = (pf * u_face * hbar * 0.5 - cs_t * 0.5 * (pr**2 - p**2)) * dr
        res += gt
        res -= np.roll(gt, 1, axis=1)
        dgl = (wl * u_face * hbar * 0.5 + cs_t * p) * dr
        dgr = (wr * u_face * hbar * 0.5 - cs_t * pr) * dr
        jl, jr = idx, np.roll(idx, -1, axis=1)
        add(jl, jl, dgl)
        add(jl, jr, dgr)
        add(jr, jl, -dgl)
        add(jr, jr, -dgr)
        jac = sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(n_r * n_theta, n_r * n_theta),
        )
        return res, jac, g1, g2

    scale = None
    n_iter = 0
    err_prev = math.inf
    for n_iter in range(1, max_iter + 1):  # noqa: B007 - reported below
        res, jac, g1, g2 = residual_and_jacobian(p)
        if scale is None:
            scale = float(np.max(np.abs(g2))) + 1e-300
        err = float(np.max(np.abs(res))) / scale
        # converged, or stalled at the rounding floor of the sparse solve
        if err < tol or (err < 1e3 * tol and err > 0.3 * err_prev):
            break
        err_prev = err
        dp = spla.spsolve(jac.tocsc(), -res.ravel()).reshape(p.shape)
        lam = 1.0
        while np.any(p + lam * dp <= 0.0) and lam > 1e-6:
            lam *= 0.5
        p = p + lam * dp
    else:
        raise RuntimeError(f"2-D Reynolds Newton did not converge (residual {err:.3g})")
    rt = op.gas_constant_j_per_kg_k * float(op.temperature_k)
    force = float(n_g * np.sum(p * r[:, None]) * dr * dth)
    leak_in = float(-n_g * np.sum(g1) / rt)  # flow leaving the face at r1 (inwards)
    leak_out = float(-n_g * np.sum(g2) / rt)  # flow entering at r2
    return Reynolds2DSolution(
        gap_m=float(gap_m),
        n_grooves=n_g,
        r_m=r,
        theta_rad=th,
        h_m=h,
        p_pa=p,
        opening_force_n=force,
        leakage_kg_s=leak_in,
        leakage_outer_kg_s=leak_out,
        newton_iterations=n_iter,
    )
