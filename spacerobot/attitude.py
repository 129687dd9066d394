"""Base attitude: roll-pitch-yaw Euler angles (phi, theta, psi).

Convention (docs/conventions.md, section "Attitude"): the rotation from the base body frame to
the inertial frame is R = Rz(psi) Ry(theta) Rx(phi) -- the matrix the paper expands in Eq. 1
(its product "R_phi R_theta R_psi" and entries 13, 32, 33 are misprints). The body angular
velocity is omega_body = E(phi, theta) [phi_dot, theta_dot, psi_dot] (Eq. 2 corrected).
Singular at theta = +-pi/2.
"""
from __future__ import annotations

import math

import numpy as np


def rot_x(a: float) -> np.ndarray:
    """Rotation matrix about x by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation matrix about y by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Rotation matrix about z by angle a (rad)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_matrix(euler) -> np.ndarray:
    """Base-to-inertial rotation R = Rz(psi) Ry(theta) Rx(phi) for euler = (phi, theta, psi) rad."""
    phi, theta, psi = euler
    return rot_z(psi) @ rot_y(theta) @ rot_x(phi)


def body_rate_matrix(euler) -> np.ndarray:
    """E with omega_body = E @ euler_rates (rad/s), for euler = (phi, theta, psi) rad (Eq. 2)."""
    phi, theta, _ = euler
    sf, cf = np.sin(phi), np.cos(phi)
    st, ct = np.sin(theta), np.cos(theta)
    return np.array([[1.0, 0.0, -st],
                     [0.0, cf, sf * ct],
                     [0.0, -sf, cf * ct]])


def generalized_from_body_torque(euler, tau_body) -> np.ndarray:
    """Generalized force E^T tau_body on (phi, theta, psi) of a body-frame torque (N m) about
    the base CoM (written out: this runs at every integrator stage)."""
    phi, theta = euler[0], euler[1]
    sf, cf, st, ct = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    tx, ty, tz = tau_body.tolist() if isinstance(tau_body, np.ndarray) else tau_body
    return np.array([tx, cf * ty - sf * tz, -st * tx + sf * ct * ty + cf * ct * tz])


def body_torque_from_generalized(euler, q_euler) -> np.ndarray:
    """Physical base torque tau_body = E^-T Q (N m, body frame) whose generalized force on the
    Euler coordinates is ``q_euler``, with E^-1 = [[1, sf tt, cf tt], [0, cf, -sf],
    [0, sf/ct, cf/ct]] (tt = tan theta)."""
    phi, theta = float(euler[0]), float(euler[1])
    sf, cf, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    qf, qt, qp = (float(v) for v in q_euler)
    return np.array([qf, sf * tt * qf + cf * qt + sf / ct * qp, cf * tt * qf - sf * qt + cf / ct * qp])
