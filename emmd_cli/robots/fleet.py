"""A fleet: several robots in one time average, kept apart along synchronized segments.

:class:`FleetRobot` composes agents that each implement :class:`emmd_cli.robots.Robot` (its variables the
agents' variables side by side, its poses theirs stacked agent by agent, as the objective's one time average
wants them), and adds one constraint: every two agents at least ``separation`` apart over every step, with
both moving linearly between their positions at the same times. Over step k the two agents' difference is
d(u) = d_k + u (d_{k+1} - d_k), u in [0, 1], so its least length is taken at
u* = clip(-d_k . e / |e|^2, 0, 1), e = d_{k+1} - d_k, exactly; by Danskin's theorem the gradient of the least
squared length is that of |d(u*)|^2 with u* held. Constraint, scaled: (s^2 - |d(u*)|^2) / s^2 <= 0 with
s = separation + margin (the agents' curves may stray ``margin`` in all from their chords). Lengths in the
agents' internal units.
"""

from __future__ import annotations

import copy
from itertools import combinations

import numpy as np

from emmd_cli.robots.arm_links import closest_links
from emmd_cli.solver.blocks import Part, agent_parts


def closest_approach(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For positions A, B (T, d) of two agents at the same times: the least distance (T - 1,) over each step
    (both moving linearly) and the difference d(u*) (T - 1, d) where it is reached."""
    d0, d1 = A[:-1] - B[:-1], A[1:] - B[1:]
    e = d1 - d0
    ee = np.sum(e * e, axis=1)
    u = np.clip(-np.sum(d0 * e, axis=1) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    u = np.where(ee > 0, u, 0.0)
    D = d0 + u[:, None] * e
    return np.linalg.norm(D, axis=1), D, u


class FleetRobot:
    """Agents (robots of one kind, each with its own variables) in one time average, ``separation`` apart."""

    def __init__(self, agents: list, separation: float = 0.0, margin: float = 0.0):
        self.agents = list(agents)
        self.separation, self.margin = float(separation), float(margin)
        self.projection_rounds = max(a.projection_rounds for a in self.agents)
        self._sizes = None

    # --- variables -------------------------------------------------------------------------------
    def pack(self, parts: list[np.ndarray]) -> np.ndarray:
        self._sizes = [len(p) for p in parts]
        return np.concatenate(parts)

    def split(self, z: np.ndarray) -> list[np.ndarray]:
        return np.split(z, np.cumsum(self._sizes)[:-1])

    def poses(self, z):
        out = [a.poses(za) for a, za in zip(self.agents, self.split(z))]
        R = None if out[0][1] is None else np.concatenate([r for _, r in out])
        return np.concatenate([p for p, _ in out]), R

    def positions(self, z) -> list[np.ndarray]:
        """Each agent's positions (T, d), internal units."""
        return [a.poses(za)[0] for a, za in zip(self.agents, self.split(z))]

    def chain(self, z, gP, gD):
        parts, k = [], 0
        for a, za in zip(self.agents, self.split(z)):
            n = len(a.poses(za)[0])
            parts.append(a.chain(za, gP[k:k + n], None if gD is None else gD[k:k + n]))
            k += n
        return np.concatenate(parts)

    def _each(self, name, z):
        return np.concatenate([getattr(a, name)(za) for a, za in zip(self.agents, self.split(z))])

    def recentre(self, z):
        return self._each("recentre", z)

    def finish(self, z):
        return self._each("finish", z)

    # the restoration's fallback moves (drones have them), each agent's in turn; absent when the agents lack them
    @property
    def escape(self):
        return self._fallback("escape")

    @property
    def reroute(self):
        return self._fallback("reroute")

    def _fallback(self, name):
        if not hasattr(self.agents[0], name):
            raise AttributeError(name)
        return lambda z: self._each(name, z)

    def freeze(self, z) -> None:
        for a, za in zip(self.agents, [None] * len(self.agents) if z is None else self.split(z)):
            a.freeze(za)

    @property
    def crossings(self):
        """The agents' zone barrier (:meth:`through_zones`), or None."""
        return getattr(self.agents[0], "crossings", None)

    def through_zones(self, z) -> int:
        return sum(a.through_zones(za) for a, za in zip(self.agents, self.split(z)))

    # the restoration swaps every agent's clearance surface, clearance and segment points at once
    @property
    def surface(self):
        return self.agents[0].surface

    @surface.setter
    def surface(self, value):
        """Each agent its own copy: a surface linearizes at one agent's points (``freeze``)."""
        for a in self.agents:
            twin = value.copy() if hasattr(value, "copy") else copy.copy(value)
            twin._lin = None
            a.surface = twin

    @property
    def clearance(self):
        return self.agents[0].clearance

    @clearance.setter
    def clearance(self, value):
        for a in self.agents:
            a.clearance = value

    @property
    def segment_u(self):
        parts = [a.segment_u for a in self.agents]
        return None if any(p is None for p in parts) else np.concatenate(parts)

    @segment_u.setter
    def segment_u(self, value):
        """None, or the per-segment parameters of all agents side by side (each T - 1)."""
        parts = [None] * len(self.agents) if value is None else np.split(np.asarray(value), len(self.agents))
        for a, u in zip(self.agents, parts):
            a.segment_u = u

    # --- cost and constraints --------------------------------------------------------------------
    def running_cost(self, z):
        out = [a.running_cost(za) for a, za in zip(self.agents, self.split(z))]
        return float(sum(v for v, _ in out)), np.concatenate([g for _, g in out])

    def _blocks(self, name, z):
        zs = self.split(z)
        blocks = [getattr(a, name)(za) for a, za in zip(self.agents, zs)]
        values = [v for v, _ in blocks]
        cuts = np.cumsum([len(v) for v in values])[:-1]

        def vjp(v):
            return np.concatenate([f(part) for (_, f), part in zip(blocks, np.split(v, cuts))])

        return np.concatenate(values), vjp, zs

    def layout(self) -> tuple[list[Part], list[Part]]:
        """Every agent's parts, then the separation of every two agents over every step."""
        layouts = [a.layout() for a in self.agents]
        eq = [p for k, (e, _) in enumerate(layouts) for p in agent_parts(e, k)]
        ineq = [p for k, (_, g) in enumerate(layouts) for p in agent_parts(g, k)]
        return eq, ineq + self._separation_parts()

    def _separation_parts(self) -> list[Part]:
        if self.separation <= 0 or len(self.agents) < 2:
            return []
        steps = self.agents[0].horizon - 1
        return [Part("separation", (steps,), ("step",), (("agent", a), ("other", b)))
                for a, b in combinations(range(len(self.agents)), 2)]

    def equality(self, z):
        values, vjp, _ = self._blocks("equality", z)
        return values, vjp

    def inequality(self, z):
        values, vjp, zs = self._blocks("inequality", z)
        if self.separation <= 0 or len(self.agents) < 2:
            return values, vjp
        P = self.positions(z)
        s2 = (self.separation + self.margin) ** 2
        pairs = list(combinations(range(len(self.agents)), 2))
        rows, grads = [], []
        for a, b in pairs:
            dist, D, u = closest_approach(P[a], P[b])
            rows.append((s2 - dist ** 2) / s2)
            grads.append((D, u))
        n_own = len(values)

        def vjp_all(v):
            out = vjp(v[:n_own])
            gP = [np.zeros_like(p) for p in P]
            k = n_own
            for (a, b), (D, u) in zip(pairs, grads):
                w = v[k:k + len(u)]
                k += len(u)
                g = (-2.0 / s2) * w[:, None] * D  # d(-|d|^2)/d(d) at u*, scaled
                for target, sign in ((a, 1.0), (b, -1.0)):
                    gP[target][:-1] += sign * (1.0 - u)[:, None] * g
                    gP[target][1:] += sign * u[:, None] * g
            parts = []
            for agent, za, g in zip(self.agents, zs, gP):
                parts.append(agent.chain(za, g, None if agent.poses(za)[1] is None else np.zeros_like(g)))
            return out + np.concatenate(parts)

        return np.concatenate([values, *rows]), vjp_all

    def violation(self, z) -> float:
        v = max(a.violation(za) for a, za in zip(self.agents, self.split(z)))
        if self.separation > 0 and len(self.agents) > 1:
            P = self.positions(z)
            s = self.separation + self.margin
            for a, b in combinations(range(len(P)), 2):
                v = max(v, float(np.max(1.0 - closest_approach(P[a], P[b])[0] / s)))
        return float(max(0.0, v))


LINK_SUBSTEPS = 4  # an arm fleet's separation is kept at this many configurations per joint step


class ArmFleet(FleetRobot):
    """Arms (:class:`emmd_cli.robots.panda.PandaRobot`, each with its base) in one time average, every two
    kept ``separation`` (+ ``margin``) apart between their skeletons (:mod:`emmd_cli.robots.arm_links`: the
    polyline through joint axes, flange and camera) at LINK_SUBSTEPS configurations of every joint step
    (q_t + k/LINK_SUBSTEPS (q_{t+1} - q_t)) and at the last: the least distance between any two segments,
    exactly (closest points of segments), its gradient by Danskin's theorem with the closest pair and their
    parameters held. Constraint, scaled: (s^2 - d^2) / s^2 <= 0. Internal units."""

    def _configurations(self, z):
        """Each arm's joint angles (T, 7), its sub-step configurations (n, 7) and their weights on q_t and
        q_{t+1} (n,) with the step index (n,)."""
        Qs = [a.joints(za) for a, za in zip(self.agents, self.split(z))]
        T = len(Qs[0])
        f = np.tile(np.arange(LINK_SUBSTEPS) / LINK_SUBSTEPS, T - 1)
        t = np.repeat(np.arange(T - 1), LINK_SUBSTEPS)
        f, t = np.append(f, 0.0), np.append(t, T - 1)  # and the last configuration itself
        nxt = np.minimum(t + 1, T - 1)
        return Qs, f, t, nxt, [Q[t] + f[:, None] * (Q[nxt] - Q[t]) for Q in Qs]

    def _pairs(self, z, jacobian: bool):
        """The configurations (:meth:`_configurations`), each arm's skeleton Jacobians there (with ``jacobian``)
        and, for every two arms, their closest links there."""
        Qs, f, t, nxt, C = self._configurations(z)
        X, J = zip(*(a.links(c, jacobian=jacobian) for a, c in zip(self.agents, C)))
        pairs = [(a, b, closest_links(X[a], X[b])) for a, b in combinations(range(len(self.agents)), 2)]
        return Qs, f, t, nxt, J, pairs

    def _separation_parts(self) -> list[Part]:
        if self.separation <= 0:
            return []
        configurations = LINK_SUBSTEPS * (self.agents[0].horizon - 1) + 1
        return [Part("separation", (configurations,), ("configuration",), (("agent", a), ("other", b)))
                for a, b in combinations(range(len(self.agents)), 2)]

    def inequality(self, z):
        values, vjp, _ = self._blocks("inequality", z)
        if self.separation <= 0:
            return values, vjp
        Qs, f, t, nxt, jacobians, pairs = self._pairs(z, jacobian=True)
        s2 = (self.separation + self.margin) ** 2
        rows = [(s2 - near[0] ** 2) / s2 for _, _, near in pairs]
        n_own = len(values)

        def vjp_all(v):
            out = vjp(v[:n_own])
            gq = [np.zeros_like(Q) for Q in Qs]
            k = n_own
            for (a, b, (dist, i, j, s, u, D)), row in zip(pairs, rows):
                w = (-2.0 / s2) * v[k:k + len(row)]
                k += len(row)
                rng = np.arange(len(row))
                for arm, seg, par, sign in ((a, i, s, 1.0), (b, j, u, -1.0)):
                    J = jacobians[arm]
                    g = sign * w[:, None] * D  # d(-d^2)/d(closest point), scaled
                    gc = (np.einsum("nkq,nk->nq", J[rng, seg], g * (1.0 - par)[:, None])
                          + np.einsum("nkq,nk->nq", J[rng, seg + 1], g * par[:, None]))
                    np.add.at(gq[arm], t, (1.0 - f)[:, None] * gc)
                    np.add.at(gq[arm], nxt, f[:, None] * gc)
            parts = [gq_a.ravel() * agent._mask for agent, gq_a in zip(self.agents, gq)]
            return out + np.concatenate(parts)

        return np.concatenate([values, *rows]), vjp_all

    def violation(self, z) -> float:
        v = max(a.violation(za) for a, za in zip(self.agents, self.split(z)))
        if self.separation > 0:
            s = self.separation + self.margin
            for *_, near in self._pairs(z, jacobian=False)[-1]:
                v = max(v, float(np.max(1.0 - near[0] / s)))
        return float(max(0.0, v))
