"""Soft-string torque and drag (Johancsik, Friesen & Dawson 1984): tension and wall normal force.

The string is a cable lying on the low or high side of the hole. For an element of
measured length ``l`` at inclination ``theta`` with buoyed weight ``w`` per length, the
effective tension ``T`` rises from the bit upwards by ``w cos(theta)`` per length (a
rotating string: the wall friction acts around the pipe, not along it), starting from
``-WOB`` at the bit (compression). The normal force per length is the vector sum of the
weight's component normal to the pipe and the tension pulled round the survey's
curvature; in the vertical plane of a survey without azimuth changes it is

    n = | T dtheta/ds - w sin(theta) |

(``s`` the measured depth downwards): in a build section, tension lifts the pipe towards
the high side against its weight; in a drop section the two add. This is the vector form
``|T dt/ds + w z_perp|`` the peers use (DrillPyze ``geometry.normal_force``) with the
azimuth held. The wall torque of the element at kinetic friction is ``mu n l r`` with ``r``
the pipe's outer radius.

All quantities SI: m, rad, N, N/m.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class SoftStringLoads:
    """Tension and normal force of every element of a string, top first.

    Attributes
    ----------
    tension : ndarray (E,)
        Effective axial tension at each element's middle [N] (negative: compression).
    curvature : ndarray (E,)
        d(theta)/ds over each element [rad/m].
    normal_force : ndarray (E,)
        Wall normal force per length [N/m].
    """

    tension: np.ndarray
    curvature: np.ndarray
    normal_force: np.ndarray


def soft_string_loads(node_depth: np.ndarray, inclination: Callable[[np.ndarray], np.ndarray],
                      buoyed_weight: np.ndarray, weight_on_bit: float) -> SoftStringLoads:
    """Tension and normal force of the elements between ``node_depth`` (top to bit).

    Parameters
    ----------
    node_depth : ndarray (E + 1,)
        Measured depth of the element ends [m], increasing.
    inclination : callable
        Inclination [rad] at measured depths [m] (the survey).
    buoyed_weight : ndarray (E,)
        Buoyed weight per length of each element [N/m].
    weight_on_bit : float
        Axial load on the bit [N] (0 off bottom).

    Returns
    -------
    SoftStringLoads
    """
    depth = np.asarray(node_depth, dtype=float)
    w = np.asarray(buoyed_weight, dtype=float)
    length = np.diff(depth)
    mid_inc = np.asarray(inclination(0.5 * (depth[:-1] + depth[1:])), dtype=float)
    curvature = np.diff(np.asarray(inclination(depth), dtype=float)) / length
    # axial weight of each element; tension at an element's middle carries everything below it
    axial = w * length * np.cos(mid_inc)
    below = np.concatenate([np.cumsum(axial[::-1])[::-1][1:], [0.0]])
    tension = -float(weight_on_bit) + below + 0.5 * axial
    normal = np.abs(tension * curvature - w * np.sin(mid_inc))
    return SoftStringLoads(tension, curvature, normal)
