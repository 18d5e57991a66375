"""The order of a function's straight-line statements: latency-aware list scheduling.

The tape lists intermediates in the order the derivation first asked for them, so a function
that reuses another's work (forward dynamics: the mass matrix, then the bias forces, then the
LDL^T) runs its longest dependency chain, seven dependent divisions and the substitutions,
last, with nothing left to overlap it: an out-of-order core only looks a few hundred
instructions ahead. Reordered so that the chains that are long start early and the short
work fills the gaps, the same operations run up to a third faster: measured on an AMD EPYC
(bench/run_bench.py, 2026-12-24), the Panda's forward dynamics 188 -> 149 ns at -O2 and
182 -> 129 ns at -O3 -march=native, the UR5's 105 -> 90 and 114 -> 77 ns, inverse dynamics
3-25 % and H up to 13 % faster (the UR5's H at -O2 2 % slower), C qd and G unchanged (their
chains are short already).

The schedule simulates a machine that issues ISSUE_WIDTH operations a cycle: each statement
takes ops / ISSUE_WIDTH cycles to issue and its value is ready `latency` cycles after (the
depth of its expression, counted as the C printer evaluates it: LATENCY per operation, a
division or a call dearer); among the statements whose operands are ready at the current
cycle it takes the one with the longest remaining path to any output (its height), ties in
tape order; but while LIVE_LIMIT values are live (computed, with readers still to come) it
takes the one that frees the most of them, then by height, since gcc spills the excess (at
-march=native on the EPYC into general registers, vmovq each way): without the limit the
SO-101's inverse dynamics ran 103 ns at -O3 -march=native against 90 in tape order, with it
78, the other functions within 4 %. Nothing else changes: the same statements, operations and values (IEEE
arithmetic does not depend on the order of independent statements), so the outputs are
bitwise those of tape order. sin/cos of an input angle stay first, where the prologue
computes them as one block (templates/trig.j2).
"""
from __future__ import annotations

import heapq

import sympy as sp

ISSUE_WIDTH = 4
LIVE_LIMIT = 24      # of the 32 vector registers of AVX-512 (16 without it: gcc spills sooner)
LATENCY = {"add": 3, "mul": 3, "div": 13, "call": 40}


def expression_latency(e) -> float:
    """Cycles from e's operands to its value: a sum or product of k terms is a chain of k - 1
    operations after its slowest term (the printer folds from the left)."""
    if e.is_Atom or not e.args:
        return 0
    if e.is_Pow:
        exp = e.exp
        steps = int(exp) - 1 if exp.is_Integer and exp > 1 else 1
        kind = "mul" if exp.is_Integer and exp > 1 else "div" if exp == -1 else "call"
        return expression_latency(e.base) + steps * LATENCY[kind]
    if e.is_Add or e.is_Mul:
        step = LATENCY["add" if e.is_Add else "mul"]
        terms = sorted((expression_latency(a) for a in e.args if not (e.is_Mul and a == -1)), reverse=True)
        latency = terms[0]
        for term in terms[1:]:
            latency = max(latency, term) + step
        return latency
    return LATENCY["call"] + max(expression_latency(a) for a in e.args)


def latency_order(program, facts, latencies: dict) -> list:
    """`program` (tape Assignments in dependency order) reordered by the list schedule above;
    facts(a) is (a's operation count, .., the symbols it reads, ..), `latencies` a cache by
    target shared by the functions that print the same assignments."""
    n = len(program)
    at = {a.target: k for k, a in enumerate(program)}
    users = [[] for _ in range(n)]
    missing = [0] * n
    reads = [[at[s] for s in facts(a)[2] if s in at] for a in program]
    for k, operands in enumerate(reads):
        for d in operands:
            users[d].append(k)
        missing[k] = len(operands)
    latency = []
    for a in program:
        if a.target not in latencies:
            latencies[a.target] = max(expression_latency(a.value), 1)
        latency.append(latencies[a.target])
    height = [0.0] * n
    for k in reversed(range(n)):
        height[k] = latency[k] + max((height[u] for u in users[k]), default=0)
    first = [k for k, a in enumerate(program) if isinstance(a.value, (sp.sin, sp.cos)) and not missing[k]]
    order, start = list(first), [0.0] * n
    waiting = [(0.0, k) for k in range(n) if not missing[k] and k not in set(first)]
    heapq.heapify(waiting)
    ready, cycle = [], 0.0
    pending = [len(u) for u in users]      # readers not yet scheduled, per statement
    live = 0

    def relief(k):                         # live values k frees, less the one it defines
        return sum(1 for d in reads[k] if pending[d] == 1) - (1 if users[k] else 0)

    def issued(k, at_cycle):
        for u in users[k]:
            start[u] = max(start[u], at_cycle + latency[k])
            missing[u] -= 1
            if not missing[u]:
                heapq.heappush(waiting, (start[u], u))

    for k in first:
        issued(k, 0.0)
    while waiting or ready:
        while waiting and waiting[0][0] <= cycle:
            k = heapq.heappop(waiting)[1]
            heapq.heappush(ready, (-height[k], k))
        if not ready:
            cycle = waiting[0][0]
            continue
        if live >= LIVE_LIMIT:
            entry = max(ready, key=lambda e: (relief(e[1]), -e[0], -e[1]))
            ready.remove(entry)
            heapq.heapify(ready)
            k = entry[1]
        else:
            k = heapq.heappop(ready)[1]
        order.append(k)
        for d in reads[k]:
            pending[d] -= 1
            live -= pending[d] == 0
        live += bool(users[k])
        issued(k, cycle)
        cycle += max(facts(program[k])[0], 1) / ISSUE_WIDTH
    return [program[k] for k in order]
