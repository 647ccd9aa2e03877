"""Colouring of the bodies for the integrator's finite-difference Jacobian (:mod:`mbsim.stepper`)."""

from __future__ import annotations

import numpy as np

from mbsim.forces import pairs
from mbsim.model import Model


def colors(model: Model):
    """Groups of bodies whose columns of ``∂u̇/∂(x, u)`` can be differenced together.

    Perturbing body c changes the loads on c and on the bodies coupled to it by force elements,
    and the constraints of c's joint cluster; the accelerations then change on the joint
    clusters of all those bodies, ``R(c)``. Bodies with disjoint ``R`` share a colour (greedy).
    Returns a tuple of ``(bodies, rows)``: the bodies of a colour and, per body, ``R(c)``.
    """
    n = model.n_bodies
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for s in model.joint_sets:
        for i, j in zip(s.body_i, s.body_j):
            if i >= 0 and j >= 0:
                parent[find(i)] = find(j)
    cluster = {}
    for b in range(n):
        cluster.setdefault(find(b), set()).add(b)
    neighbours = [{b} for b in range(n)]
    for e in model.elements:
        for i, j in pairs(e):
            if i >= 0 and j >= 0:
                neighbours[i].add(j)
                neighbours[j].add(i)
    reach = [set().union(*(cluster[find(d)] for d in neighbours[c])) for c in range(n)]
    colors: list[tuple[list[int], set[int]]] = []
    for c in range(n):
        for members, used in colors:
            if not (reach[c] & used):
                members.append(c)
                used |= reach[c]
                break
        else:
            colors.append(([c], set(reach[c])))
    return tuple((np.array(m), {c: np.array(sorted(reach[c])) for c in m}) for m, _ in colors)
