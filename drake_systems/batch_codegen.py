"""Generator of drake_systems/_batch_lanes.py: the batch engine's plant as straight-line code.

`drake_systems.batch._dynamics` is the readable form of the equations (checked against
MultibodyPlant). For speed the sweep runs the same equations unrolled into straight-line
scalar code (every Jacobian entry, mass-matrix entry and Cholesky step a local variable) inside
a loop over lanes (independent cases integrated in lockstep): no loops, no memory traffic
between statements, and a loop body the compiler can vectorise across lanes.

Run `python -m drake_systems.batch_codegen` after changing the equations; a test checks that
the generated file is up to date and that it agrees with `batch._dynamics`.
"""

from __future__ import annotations

from pathlib import Path

TARGET = Path(__file__).with_name("_batch_lanes.py")

# Rows of the lane buffers.
TRIG_ROWS = ("sa", "ca", "sb", "cb", "ss", "cs", "sr", "cr", "sp", "cp", "sy", "cy")
PARAM_ROWS = ("m1", "m2", "l1", "l2", "g", "d1", "d2", "ds", "A", "Ixx", "Iyy", "Izz")
# Outputs besides xdot: w_WB_B (3), then R_WB[1,0], R_WB[0,0] (yaw), z_C.z, z_B.z, cos(pitch)
AUX_ROWS = ("wB0", "wB1", "wB2", "R10", "R00", "zc2", "R22", "cp")


class _Code:
    def __init__(self):
        self.lines: list[str] = []

    def let(self, name: str, expr: str) -> str:
        self.lines.append(f"{name} = {expr}")
        return name

    def vec(self, name: str, exprs) -> tuple[str, str, str]:
        return tuple(self.let(f"{name}{i}", e) for i, e in enumerate(exprs))

    def cross(self, name: str, a, b) -> tuple[str, str, str]:
        return self.vec(name, (f"{a[1]} * {b[2]} - {a[2]} * {b[1]}",
                               f"{a[2]} * {b[0]} - {a[0]} * {b[2]}",
                               f"{a[0]} * {b[1]} - {a[1]} * {b[0]}"))


def _dot(a, b) -> str:
    return " + ".join(f"{x} * {y}" for x, y in zip(a, b, strict=True))


def _body() -> list[str]:
    c = _Code()
    # Rotations (see batch._kinematics).
    xc = c.vec("xc", ("cb", "sa * sb", "-ca * sb"))
    yc = ("0.0", "ca", "sa")
    zc = c.vec("zc", ("sb", "-sa * cb", "ca * cb"))
    xk = c.vec("xk", (f"cs * {xc[0]}", f"cs * {xc[1]} + ss * {yc[1]}",
                      f"cs * {xc[2]} + ss * {yc[2]}"))
    yk = c.vec("yk", (f"-ss * {xc[0]}", f"-ss * {xc[1]} + cs * {yc[1]}",
                      f"-ss * {xc[2]} + cs * {yc[2]}"))
    RWK = [[xk[i], yk[i], zc[i]] for i in range(3)]
    kj = {}
    kj["00"] = c.let("kj00", "cy * cp")
    kj["01"] = c.let("kj01", "cy * sp * sr - sy * cr")
    kj["02"] = c.let("kj02", "cy * sp * cr + sy * sr")
    kj["10"] = c.let("kj10", "sy * cp")
    kj["11"] = c.let("kj11", "sy * sp * sr + cy * cr")
    kj["12"] = c.let("kj12", "sy * sp * cr - cy * sr")
    kj["20"] = c.let("kj20", "-sp")
    kj["21"] = c.let("kj21", "cp * sr")
    kj["22"] = c.let("kj22", "cp * cr")
    R = [[c.let(f"R{i}{j}", _dot(RWK[i], [kj[f"{m}{j}"] for m in range(3)]))
          for j in range(3)] for i in range(3)]
    pH = c.vec("pH", tuple(f"-l1 * {zc[i]}" for i in range(3)))
    rB = c.vec("rB", tuple(f"-l2 * {R[i][2]}" for i in range(3)))
    pB = c.vec("pB", tuple(f"{pH[i]} + {rB[i]}" for i in range(3)))
    # Angular Jacobian rows (world) and linear ones of Bo and H.
    Jw = [("1.0", "0.0", "0.0"), yc, zc, xk, yk, zc]
    Jv = [c.cross(f"Jv{j}_", Jw[j], pB) for j in range(2)]
    Jv += [c.cross(f"Jv{j}_", Jw[j], rB) for j in range(2, 6)]
    Jv[0] = ("0.0", Jv[0][1], Jv[0][2])  # Wx x pB has no x component
    hv = [c.cross(f"hv{j}_", Jw[j], pH) for j in range(2)]
    hv[0] = ("0.0", hv[0][1], hv[0][2])
    # Velocities.
    wc = c.vec("wc", ("v0", "v1 * ca", "v1 * sa"))
    wk = c.vec("wk", tuple(f"{wc[i]} + v2 * {zc[i]}" for i in range(3)))
    wr = c.vec("wr", tuple(f"{RWK[i][0]} * v3 + {RWK[i][1]} * v4 + {RWK[i][2]} * v5"
                           for i in range(3)))
    wb = c.vec("wb", tuple(f"{wk[i]} + {wr[i]}" for i in range(3)))
    # Bias accelerations.
    ac = ("0.0", c.let("ac1", "-v0 * v1 * sa"), c.let("ac2", "v0 * v1 * ca"))
    sz = c.vec("sz", tuple(f"v2 * {zc[i]}" for i in range(3)))
    t = c.cross("t1_", wc, sz)
    ak = c.vec("ak", (t[0], f"{ac[1]} + {t[1]}", f"{ac[2]} + {t[2]}"))
    t = c.cross("t2_", wk, wr)
    ab = c.vec("ab", tuple(f"{ak[i]} + {t[i]}" for i in range(3)))
    t = c.cross("t3_", ac, pH)
    vh = c.cross("vh", wc, pH)
    s = c.cross("s3_", wc, vh)
    aH = c.vec("aH", tuple(f"{t[i]} + {s[i]}" for i in range(3)))
    t = c.cross("t4_", ab, rB)
    vr = c.cross("vr", wb, rB)
    s = c.cross("s4_", wb, vr)
    aB = c.vec("aB", tuple(f"{aH[i]} + {t[i]} + {s[i]}" for i in range(3)))
    RT = [[R[j][i] for j in range(3)] for i in range(3)]  # R_WB'
    wB = c.vec("wB", tuple(_dot(RT[i], wb) for i in range(3)))
    aBB = c.vec("aBB", tuple(_dot(RT[i], ab) for i in range(3)))
    Iw = c.vec("IwB", (f"Ixx * {wB[0]}", f"Iyy * {wB[1]}", f"Izz * {wB[2]}"))
    gy = c.cross("gy", wB, Iw)
    hB = c.vec("hB", (f"Ixx * {aBB[0]} + {gy[0]} - u3", f"Iyy * {aBB[1]} + {gy[1]} - u4",
                      f"Izz * {aBB[2]} + {gy[2]} - u5"))
    RF = [_dot(R[i], ("u0", "u1", "u2")) for i in range(3)]
    fB = c.vec("fB", (f"m2 * {aB[0]} - ({RF[0]})", f"m2 * {aB[1]} - ({RF[1]})",
                      f"m2 * ({aB[2]} + g) - ({RF[2]})"))
    fH = c.vec("fH", (f"m1 * {aH[0]}", f"m1 * {aH[1]}", f"m1 * ({aH[2]} + g)"))
    zw = c.let("zw", _dot(zc, wk))
    za = c.let("za", _dot(zc, ak))
    Ia = c.vec("Ia", tuple(f"0.5 * A * ({ak[i]} + {zc[i]} * {za})" for i in range(3)))
    IwK = c.vec("IwK", tuple(f"0.5 * A * ({wk[i]} + {zc[i]} * {zw})" for i in range(3)))
    t = c.cross("t5_", wk, IwK)
    hK = c.vec("hK", tuple(f"{Ia[i]} + {t[i]}" for i in range(3)))
    # Platform angular Jacobian in B.
    JB = [c.vec(f"JB{j}_", tuple(_dot(RT[i], Jw[j]) for i in range(3))) for j in range(6)]
    damping = ("d1", "d1", "ds", "d2", "d2", "d2")
    for j in range(6):
        expr = f"-({_dot(JB[j], hB)}) - ({_dot(Jv[j], fB)})"
        if j < 3:
            expr += f" - ({_dot(Jw[j], hK)})"
        if j < 2:
            expr += f" - ({_dot(hv[j], fH)})"
        expr += f" - {damping[j]} * v{j}"
        c.let(f"rhs{j}", expr)
    # Mass matrix, lower triangle.
    Jz = [c.let(f"Jz{i}", _dot(zc, Jw[i])) for i in range(3)]
    for i in range(6):
        for j in range(i + 1):
            expr = (f"Ixx * {JB[i][0]} * {JB[j][0]} + Iyy * {JB[i][1]} * {JB[j][1]}"
                    f" + Izz * {JB[i][2]} * {JB[j][2]} + m2 * ({_dot(Jv[i], Jv[j])})")
            if i < 2:
                expr += f" + m1 * ({_dot(hv[i], hv[j])})"
            if i < 3:
                expr += f" + 0.5 * A * ({_dot(Jw[i], Jw[j])} + {Jz[i]} * {Jz[j]})"
            c.let(f"M{i}{j}", expr)
    # Cholesky M = L L' (L{i}{j}, inverse diagonal iL{j}) and the two triangular solves.
    for j in range(6):
        squares = "".join(f" - L{j}{k} * L{j}{k}" for k in range(j))
        c.let(f"L{j}{j}", f"math.sqrt(M{j}{j}{squares})")
        c.let(f"iL{j}", f"1.0 / L{j}{j}")
        for i in range(j + 1, 6):
            products = "".join(f" - L{i}{k} * L{j}{k}" for k in range(j))
            c.let(f"L{i}{j}", f"(M{i}{j}{products}) * iL{j}")
    for i in range(6):
        products = "".join(f" - L{i}{k} * y{k}" for k in range(i))
        c.let(f"y{i}", f"(rhs{i}{products}) * iL{i}")
    for i in range(5, -1, -1):
        products = "".join(f" - L{k}{i} * a{k}" for k in range(i + 1, 6))
        c.let(f"a{i}", f"(y{i}{products}) * iL{i}")
    # dq/dt: joint1 and hook spin rates; roll-pitch-yaw rates from w_KJ_K.
    c.let("rc", "(cy * v3 + sy * v4) / cp")
    c.let("qd3", "rc")
    c.let("qd4", "-sy * v3 + cy * v4")
    c.let("qd5", "v5 + sp * rc")
    c.let("aux_R10", R[1][0])
    c.let("aux_R00", R[0][0])
    c.let("aux_zc2", zc[2])
    c.let("aux_R22", R[2][2])
    return c.lines, wB


LANES = 8  # cases integrated in lockstep: one AVX-512 vector of doubles
# Row offsets in the flat lane buffer B (row r of lane l is B[r * LANES + l]).
ROWS = {"X": 0, "U": 12, "T": 18, "PP": 30, "XD": 42, "AUX": 54}
N_ROWS = 54 + len(AUX_ROWS)


def generate() -> str:
    body, wB = _body()
    indent = " " * 8

    def at(block: str, i: int) -> str:
        return f"B[{ROWS[block] + i} * LANES + lane]"

    reads = [f"v{i} = {at('X', 6 + i)}" for i in range(6)]
    reads += [f"u{i} = {at('U', i)}" for i in range(6)]
    reads += [f"{name} = {at('T', i)}" for i, name in enumerate(TRIG_ROWS)]
    reads += [f"{name} = {at('PP', i)}" for i, name in enumerate(PARAM_ROWS)]
    writes = [f"{at('XD', i)} = v{i}" for i in range(3)]
    writes += [f"{at('XD', i)} = qd{i}" for i in range(3, 6)]
    writes += [f"{at('XD', 6 + i)} = a{i}" for i in range(6)]
    writes += [f"{at('AUX', i)} = {wB[i]}" for i in range(3)]
    writes += [f"{at('AUX', 3 + i)} = aux_{name}"
               for i, name in enumerate(("R10", "R00", "zc2", "R22"))]
    writes += [f"{at('AUX', 7)} = cp"]
    rows = "\n".join(f"ROW_{k} = {v}" for k, v in ROWS.items())
    header = f'''# ruff: noqa: E501, F841
"""GENERATED by drake_systems/batch_codegen.py: do not edit.

The plant of drake_systems.batch (the same equations as batch._dynamics) as straight-line code
over LANES lanes (independent cases) of one flat buffer B: row r of lane l is B[r * LANES + l].
Rows: X state (12), U wrench [F_B; T_B] (6), T sin/cos of q, PP parameters; outputs
XD = dx/dt (12) and AUX.
T:   {TRIG_ROWS}
PP:  {PARAM_ROWS}
AUX: {AUX_ROWS}

One buffer with compile-time row offsets lets the compiler prove that the lanes are
independent and vectorise the loop over them (error_model="numpy" removes the
division-by-zero branches that would prevent it).
"""

import math

from numba import njit

LANES = {LANES}
N_ROWS = {N_ROWS}
{rows}


@njit(cache=True, fastmath={{"contract"}}, error_model="numpy")
def trig_lanes(B):
    """The T rows: sin and cos of q_i, i = 0..5, vectorised across lanes.

    x = k pi/2 + r with |r| <= pi/4 (Cody-Waite reduction, pi/2 in three parts), sin r and
    cos r by Cephes' minimax polynomials, then the quadrant k mod 4 picks and signs them;
    within about 1 ulp of libm's sin and cos (tests/test_sweep_engine.py), branch-free.
    """
    for i in range(6):
        for lane in range(LANES):
            x = B[i * LANES + lane]
            k = math.floor(x * 0.6366197723675814 + 0.5)
            r = ((x - k * 1.57079632673412561417e+00) - k * 6.07710050630396597660e-11
                 - k * 2.02226624879595063154e-21)
            z = r * r
            ps = (((((1.58962301576546568060e-10 * z - 2.50507477628578072866e-8) * z
                     + 2.75573136213857245213e-6) * z - 1.98412698295895385996e-4) * z
                   + 8.33333333332211858878e-3) * z - 1.66666666666666307295e-1)
            pc = (((((-1.13585365213876817300e-11 * z + 2.08757008419747316778e-9) * z
                     - 2.75573141792967388112e-7) * z + 2.48015872888517045348e-5) * z
                   - 1.38888888888730564116e-3) * z + 4.16666666666665929218e-2)
            sin_r = r + r * z * ps
            cos_r = 1.0 - 0.5 * z + z * z * pc
            quadrant = k - 4.0 * math.floor(0.25 * k)
            odd = quadrant == 1.0 or quadrant == 3.0
            sign_sin = 1.0 - 2.0 * (quadrant >= 2.0)
            sign_cos = 1.0 - 2.0 * (quadrant == 1.0 or quadrant == 2.0)
            B[({ROWS["T"]} + 2 * i) * LANES + lane] = sign_sin * (cos_r if odd else sin_r)
            B[({ROWS["T"]} + 2 * i + 1) * LANES + lane] = sign_cos * (sin_r if odd else cos_r)


@njit(cache=True, fastmath={{"contract"}}, error_model="numpy")
def derivative_lanes(B):
    """The XD and AUX rows from X, U, T (the trig of X) and PP."""
    for lane in range(LANES):
'''
    lines = reads + body + writes
    return header + "".join(f"{indent}{line}\n" for line in lines)


def main() -> None:
    TARGET.write_text(generate())
    print(f"wrote {TARGET}")


if __name__ == "__main__":
    main()
