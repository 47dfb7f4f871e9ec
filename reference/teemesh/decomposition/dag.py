"""The extrusion DAG of a decomposition and its random topological orders
(the paper's linearisation: only branching nodes are permuted)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ExtrusionDAG"]


@dataclass(frozen=True)
class ExtrusionDAG:
    """The extrusion DAG of a decomposition (the paper's linearisation).

    Attributes
    ----------
    n : int
        Number of extrusions; the nodes are ``0..n`` (``0`` = the seed, ``k`` =
        extrusion ``k`` of the default program).
    edges : tuple of (int, int)
        ``(parent, child)``, sorted: ``parent``'s extended base patch (cap and
        loop faces; the seed's rest for ``0``) meets ``child``'s base patch.
        Every edge has ``parent < child``. This relation may hold redundant
        (transitive) edges: a cap's faces stay in the patches of the
        extrusions they came from.
    immediate_edges : tuple of (int, int)
        The transitive reduction of ``edges`` (the Hasse diagram: ``p`` is an
        *immediate* predecessor of ``c``); :attr:`chains`, :attr:`branching`
        and the order sampler use it. It has the same topological orders.
    """

    n: int
    edges: tuple

    @classmethod
    def from_extrusions(cls, n: int, extrusions) -> "ExtrusionDAG":
        return cls(n, tuple(sorted((int(p), int(e.number)) for e in extrusions for p in e.parents)))

    @property
    def nodes(self) -> tuple:
        return tuple(range(self.n + 1))

    @property
    def parents(self) -> dict:
        """Extrusion (``1..n``) -> sorted tuple of its parents in :attr:`edges`."""
        out = {k: [] for k in range(1, self.n + 1)}
        for p, c in self.edges:
            out[c].append(p)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def immediate_edges(self) -> tuple:
        anc = [0] * (self.n + 1)                    # bitmask of proper ancestors
        par = self.parents
        keep = []
        for c in range(1, self.n + 1):              # parent < child: numbering is topological
            for p in par[c]:
                anc[c] |= anc[p] | (1 << p)
            for p in par[c]:
                if not any(q != p and (anc[q] >> p) & 1 for q in par[c]):
                    keep.append((p, c))
        return tuple(sorted(keep))

    @property
    def children(self) -> dict:
        """Node (``0..n``) -> sorted tuple of its immediate children."""
        out = {k: [] for k in range(self.n + 1)}
        for p, c in self.immediate_edges:
            out[p].append(c)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def immediate_parents(self) -> dict:
        """Extrusion (``1..n``) -> sorted tuple of its immediate parents."""
        out = {k: [] for k in range(1, self.n + 1)}
        for p, c in self.immediate_edges:
            out[c].append(p)
        return {k: tuple(v) for k, v in out.items()}

    @property
    def depth(self) -> int:
        """Length (edges) of the longest path from node 0 (0 for no extrusions)."""
        d = [0] * (self.n + 1)
        for p, c in sorted(self.edges, key=lambda e: e[1]):   # parent < child: numbering is topological
            d[c] = max(d[c], d[p] + 1)
        return max(d)

    @property
    def branching(self) -> tuple:
        """Nodes (0 included) with more than one immediate child."""
        return tuple(k for k, v in self.children.items() if len(v) > 1)

    @property
    def chains(self) -> tuple:
        """Maximal chains of extrusions ``1..n``, each a tuple in build order.

        Consecutive members ``u, w`` are joined by the immediate edge
        ``u -> w`` where ``u`` has exactly one immediate child and ``w``
        exactly one immediate parent; every
        extrusion is in exactly one chain (singletons included). Chains are
        sorted by their first node. The seed (node 0) is in none.
        """
        ch, pa = self.children, self.immediate_parents
        nxt = {u: ch[u][0] for u in range(1, self.n + 1) if len(ch[u]) == 1 and len(pa[ch[u][0]]) == 1}
        has_prev = set(nxt.values())
        out = []
        for u in range(1, self.n + 1):
            if u in has_prev:
                continue
            c = [u]
            while c[-1] in nxt:
                c.append(nxt[c[-1]])
            out.append(tuple(c))
        return tuple(out)

    def topological_orders(self, count: int, seed: int = 0, *, distinct: bool = True) -> list:
        """``count`` random topological orders of extrusions ``1..n`` (tuples).

        Maximal :attr:`chains` are contracted into super-nodes; super-nodes
        are ordered by Kahn's algorithm, choosing uniformly (with
        ``numpy.random.default_rng(seed)``) among the ready ones, sorted by
        first node; each chain is emitted whole, so only branching is
        permuted. Extrusion 1 (the one from the seed's start patch) always
        comes first. With ``distinct``, orders already drawn (and the default
        ``1..n``) are redrawn, up to ``20 * count`` draws in all; when the DAG
        has fewer orders, repeats fill the list.
        """
        rng = np.random.default_rng(seed)
        chains = self.chains
        head_of = {u: c[0] for c in chains for u in c}
        cid = {c[0]: i for i, c in enumerate(chains)}
        preds = [set() for _ in chains]
        for p, c in self.immediate_edges:
            if p == 0 or head_of[p] == head_of[c]:
                continue
            preds[cid[head_of[c]]].add(cid[head_of[p]])
        first = cid[head_of[1]] if self.n else None

        def draw():
            done, order = set(), []
            if first is not None:
                done.add(first)
                order.extend(chains[first])
            while len(done) < len(chains):
                ready = [i for i in range(len(chains)) if i not in done and preds[i] <= done]
                i = ready[int(rng.integers(len(ready)))]
                done.add(i)
                order.extend(chains[i])
            return tuple(order)

        seen = {tuple(range(1, self.n + 1))} if distinct else set()
        out, tries = [], 0
        while len(out) < count:
            o = draw()
            tries += 1
            if o in seen and tries < 20 * count:
                continue
            seen.add(o)
            out.append(o)
        return out

    def is_topological(self, order) -> bool:
        pos = {u: i for i, u in enumerate(order)}
        return sorted(pos) == list(range(1, self.n + 1)) and all(p == 0 or pos[p] < pos[c] for p, c in self.edges)
