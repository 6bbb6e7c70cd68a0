"""An independent, plain-NumPy transcription of MSS container.m (Lauvdal 1994,
Fossen 2001, with the 2022 correction u_P = u'[...] of eq. 30), written
statement by statement from the reference implementation's structure and
numbers rather than from jaxship's code. Used as a test oracle for the
`sr108-mss` preset and as the per-step NumPy baseline in benchmarks.

    xdot = container(x, ui)
    x  = [u v r x y psi p phi delta n]  (m/s, m/s, rad/s, m, m, rad, rad/s, rad, rad, rpm)
    ui = [delta_c n_c]                  (rad, rpm)

Two keyword options reach what container.m fixes (so tests can use ships where
a wrong sign or a reciprocal shows): xG (prime, container.m has 0; enters as
the paper's eq. 31 row operation N - xG Y, Y hydrodynamic) and T_rudder (s, the servo time
constant; container.m's delta_dot = delta_c - delta is T_rudder = 1).
"""

import math

import numpy as np


def container(x, ui, xG=0.0, T_rudder=1.0):
    x = np.asarray(x, dtype=np.float64)
    if x.shape != (10,):
        raise ValueError("x-vector must have dimension 10")
    L = 175.0
    U = math.sqrt(x[0] ** 2 + x[1] ** 2)
    if U <= 0:
        raise ValueError("The ship must have speed greater than zero")
    if x[9] <= 0:
        raise ValueError("The propeller rpm must be greater than zero")

    delta_max = 10.0
    Ddelta_max = 5.0
    n_max = 160.0

    delta_c = float(ui[0])
    n_c = float(ui[1]) / 60 * L / U

    u = x[0] / U
    v = x[1] / U
    p = x[6] * L / U
    r = x[2] * L / U
    phi = x[7]
    psi = x[5]
    delta = x[8]
    n = x[9] / 60 * L / U

    m, mx, my = 0.00792, 0.000238, 0.007049
    Ix, alphay, lx = 0.0000176, 0.05, 0.0313
    ly, Iz = 0.0313, 0.000456
    Jx, Jz = 0.0000034, 0.000419   # xG: the argument (container.m: 0.0)

    g, nabla = 9.81, 21222.0
    AR, Delta, D = 33.0376, 1.8219, 6.533
    GM = 0.3 / L
    rho, t = 1025.0, 0.175

    W = rho * g * nabla / (rho * L**2 * U**2 / 2)

    Xuu, Xvr, Xrr = -0.0004226, -0.00311, 0.00020
    Xphiphi, Xvv = -0.00020, -0.00386

    Kv, Kr, Kp = 0.0003026, -0.000063, -0.0000075
    Kphi, Kvvv, Krrr = -0.000021, 0.002843, -0.0000462
    Kvvr, Kvrr, Kvvphi = -0.000588, 0.0010565, -0.0012012
    Kvphiphi, Krrphi, Krphiphi = -0.0000793, -0.000243, 0.00003569

    Yv, Yr, Yp = -0.0116, 0.00242, 0.0
    Yphi, Yvvv, Yrrr = -0.000063, -0.109, 0.00177
    Yvvr, Yvrr, Yvvphi = 0.0214, -0.0405, 0.04605
    Yvphiphi, Yrrphi, Yrphiphi = 0.00304, 0.009325, -0.001368

    Nv, Nr, Np = -0.0038545, -0.00222, 0.000213
    Nphi, Nvvv, Nrrr = -0.0001424, 0.001492, -0.00229
    Nvvr, Nvrr, Nvvphi = -0.0424, 0.00156, -0.019058
    Nvphiphi, Nrrphi, Nrphiphi = -0.0053766, -0.0038592, 0.0024195

    kk, epsilon, xR = 0.631, 0.921, -0.5
    wp, tau, xp = 0.184, 1.09, -0.526
    cpv, cpr, ga = 0.0, 0.0, 0.088
    cRr, cRrrr, cRrrv = -0.156, -0.275, 1.96
    cRX, aH, zR = 0.71, 0.237, 0.033
    xH = -0.48

    m11 = m + mx
    m22 = m + my
    m32 = -my * ly
    m42 = my * alphay
    m33 = Ix + Jx
    m44 = Iz + Jz

    if abs(delta_c) >= delta_max * math.pi / 180:
        delta_c = math.copysign(delta_max * math.pi / 180, delta_c)
    delta_dot = (delta_c - delta) / T_rudder
    if abs(delta_dot) >= Ddelta_max * math.pi / 180:
        delta_dot = math.copysign(Ddelta_max * math.pi / 180, delta_dot)

    n_c = n_c * U / L
    n = n * U / L
    if abs(n_c) >= n_max / 60:
        n_c = math.copysign(n_max / 60, n_c)
    Tm = 5.65 / n if n > 0.3 else 18.83
    n_dot = 1 / Tm * (n_c - n) * 60

    vR = ga * v + cRr * r + cRrrr * r**3 + cRrrv * r**2 * v
    uP = u * ((1 - wp) + tau * ((v + xp * r) ** 2 + cpv * v + cpr * r))
    J = uP * U / (x[9] / 60 * D)
    KT = 0.527 - 0.455 * J
    uR = uP * epsilon * math.sqrt(1 + 8 * kk * KT / (math.pi * J**2))
    alphaR = delta + math.atan(vR / uR)
    FN = -((6.13 * Delta) / (Delta + 2.25)) * (AR / L**2) * (uR**2 + vR**2) * math.sin(alphaR)
    T = 2 * rho * D**4 / (U**2 * L**2 * rho) * KT * x[9] / 60 * abs(x[9] / 60)

    X = (Xuu * u**2 + (1 - t) * T + Xvr * v * r + Xvv * v**2 + Xrr * r**2 + Xphiphi * phi**2
         + cRX * FN * math.sin(delta) + (m + my) * v * r)
    Y = (Yv * v + Yr * r + Yp * p + Yphi * phi + Yvvv * v**3 + Yrrr * r**3 + Yvvr * v**2 * r
         + Yvrr * v * r**2 + Yvvphi * v**2 * phi + Yvphiphi * v * phi**2 + Yrrphi * r**2 * phi
         + Yrphiphi * r * phi**2 + (1 + aH) * FN * math.cos(delta) - (m + mx) * u * r)
    K = (Kv * v + Kr * r + Kp * p + Kphi * phi + Kvvv * v**3 + Krrr * r**3 + Kvvr * v**2 * r
         + Kvrr * v * r**2 + Kvvphi * v**2 * phi + Kvphiphi * v * phi**2 + Krrphi * r**2 * phi
         + Krphiphi * r * phi**2 - (1 + aH) * zR * FN * math.cos(delta) + mx * lx * u * r - W * GM * phi)
    N = (Nv * v + Nr * r + Np * p + Nphi * phi + Nvvv * v**3 + Nrrr * r**3 + Nvvr * v**2 * r
         + Nvrr * v * r**2 + Nvvphi * v**2 * phi + Nvphiphi * v * phi**2 + Nrrphi * r**2 * phi
         + Nrphiphi * r * phi**2 + (xR + aH * xH) * FN * math.cos(delta))
    # paper eq. 31: N - Y x_G, with Y the hydrodynamic force of eq. 22 (moments taken about the
    # geometric centre, paper p. 206), not the inertial -(m + mx) u r that container.m adds to its Y
    N = N - xG * (Y + (m + mx) * u * r)

    detM = m22 * m33 * m44 - m32**2 * m44 - m42**2 * m33

    return np.array([
        X * (U**2 / L) / m11,
        -((-m33 * m44 * Y + m32 * m44 * K + m42 * m33 * N) / detM) * (U**2 / L),
        ((-m42 * m33 * Y + m32 * m42 * K + N * m22 * m33 - N * m32**2) / detM) * (U**2 / L**2),
        (math.cos(psi) * u - math.sin(psi) * math.cos(phi) * v) * U,
        (math.sin(psi) * u + math.cos(psi) * math.cos(phi) * v) * U,
        math.cos(phi) * r * (U / L),
        ((-m32 * m44 * Y + K * m22 * m44 - K * m42**2 + m32 * m42 * N) / detM) * (U**2 / L**2),
        p * (U / L),
        delta_dot,
        n_dot,
    ])


def rk4(x, ui, h, **options):
    k1 = container(x, ui, **options)
    k2 = container(x + h / 2 * k1, ui, **options)
    k3 = container(x + h / 2 * k2, ui, **options)
    k4 = container(x + h * k3, ui, **options)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
