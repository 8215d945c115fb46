"""Dense linear algebra of the Rosenbrock stages, allocation-free (compiled): LU with partial
pivoting and the systems G K = b reduced by the ring positions."""

from __future__ import annotations

from numba import njit


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lu_factor(a, piv, n):
    """In-place LU with partial pivoting of the leading n x n block of a; the diagonal
    receives the reciprocals of U's pivots (for _lu_solve)."""
    for k in range(n):
        p = k
        mx = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > mx:
                mx = v
                p = i
        piv[k] = p
        if mx == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        a[k, k] = inv
        for i in range(k + 1, n):
            a[i, k] *= inv
            lik = a[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]
    return True


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _lu_solve(a, piv, x, n):
    """Solve with the LU of the leading n x n block of a (from _lu_factor); x[:n] is the
    right-hand side and is overwritten."""
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= a[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= a[i, j] * x[j]
        x[i] = s * a[i, i]


# The linear systems of a step, G K = b with G = I/(h gamma_1) - J over the integrated states,
# are solved reduced by the positions: a ring's axial position z_i (tilt a_i) has the rate
# v_i (w_i) and nothing else, so its row of G is g e_z - e_v (g = 1/(h gamma_1)) and
# K_z = (b_z + K_v) / g exactly; the other rows R then read
#   (g I - J_RR - J_RP / g) K_R = b_R + J_RP b_P / g
# with J_RP / g added to the columns of the partner velocities: N370 axial 4 unknowns
# instead of 7, with tilt 8 instead of 14. The integrated set act is, as
# linear.active_states builds it, [z (nr), v (nr), element states, (a (nr), w (nr), tilt
# element states)]; _red_split checks that and otherwise nothing is eliminated.
@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_split(act, na, nr):
    """(rings eliminated per position block: nr or 0, act index of the tilt positions or -1,
    reduced size)."""
    if nr < 1 or na < 2 * nr:
        return 0, -1, na
    for i in range(nr):
        if act[i] != 2 + i or act[nr + i] != 2 + nr + i:
            return 0, -1, na
    s2 = -1
    for i in range(2 * nr, na - 2 * nr + 1):
        if act[i] == 2 + 2 * nr:
            s2 = i
            break
    if s2 >= 0:
        for j in range(nr):
            if act[s2 + j] != 2 + 2 * nr + j or act[s2 + nr + j] != 2 + 3 * nr + j:
                s2 = -1
                break
    npos = 2 * nr if s2 >= 0 else nr
    return nr, s2, na - npos


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_segs(nrr, s2, nred):
    """The reduced unknowns r < r1 are act[r + nrr], the others act[r + 2 nrr]; the
    eliminated positions j < nrr are act[j] with the velocity of unknown j, the others
    act[s2 + j - nrr] with that of unknown s2 - 2 nrr + j. Returns (r1, positions)."""
    if nrr == 0:
        return nred, 0
    if s2 < 0:
        return nred, nrr
    return s2 - nrr, 2 * nrr


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_build(jac, act, nrr, s2, nred, g, ig, lu):
    """The reduced matrix g I - J_RR - J_RP / g into lu[:nred, :nred] and J_RP / g into
    lu[:nred, nred:nred + npos] (ig = 1 / g)."""
    r1, npos = _red_segs(nrr, s2, nred)
    for r in range(nred):
        ar = act[r + nrr] if r < r1 else act[r + 2 * nrr]
        for c in range(r1):
            lu[r, c] = -jac[ar, act[c + nrr]]
        for c in range(r1, nred):
            lu[r, c] = -jac[ar, act[c + 2 * nrr]]
        lu[r, r] += g
        for j in range(nrr):
            w = jac[ar, act[j]] * ig
            lu[r, j] -= w
            lu[r, nred + j] = w
        for j in range(nrr, npos):
            w = jac[ar, act[s2 + j - nrr]] * ig
            lu[r, s2 - 2 * nrr + j] -= w
            lu[r, nred + j] = w


@njit(cache=True, _nrt=False, error_model="numpy", inline="always")
def _red_solve(lu, piv, kst, s, nrr, s2, nred, ig, tmp):
    """Solve G K = b for row s of kst (b in, K out; indices into act) with the reduced
    system's LU (tmp: scratch of nred)."""
    r1, npos = _red_segs(nrr, s2, nred)
    for r in range(nred):
        acc = kst[s, r + nrr] if r < r1 else kst[s, r + 2 * nrr]
        for j in range(nrr):
            acc += lu[r, nred + j] * kst[s, j]
        for j in range(nrr, npos):
            acc += lu[r, nred + j] * kst[s, s2 + j - nrr]
        tmp[r] = acc
    _lu_solve(lu, piv, tmp, nred)
    for j in range(nrr):
        kst[s, j] = (kst[s, j] + tmp[j]) * ig
    for j in range(nrr, npos):
        kst[s, s2 + j - nrr] = (kst[s, s2 + j - nrr] + tmp[s2 - 2 * nrr + j]) * ig
    for r in range(r1):
        kst[s, r + nrr] = tmp[r]
    for r in range(r1, nred):
        kst[s, r + 2 * nrr] = tmp[r]
