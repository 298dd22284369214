"""Benchmark: where one SAC update's time goes, down to the floor of its own kernels.

The real update (``SoftActorCritic.update``, racing-sized inputs, one torch thread) is recorded once below
autograd with ``torch.utils._python_dispatch.TorchDispatchMode``: every ATen call of the forward passes, the
backward passes, the fused Adam steps and the Polyak average, with which earlier call produced each input.
The recording is then replayed as a chain of the same kernels on the same shapes and strides (each call
fed the outputs of the calls it used), without autograd, modules or the update's Python. It prints, per
update (median of ``--blocks`` interleaved blocks):

- ``update``: the real update;
- ``replay``: all recorded kernels in a chain (their time and ATen's dispatch; the replay loop's own cost is
  measured with the same loop doing no call and taken off);
- ``matmuls``: the matmul kernels alone (``mm``, ``addmm``, ``bmm``, ``baddbmm``), on the replay's inputs;
- ``bound``: the update's FLOPs (``torch.utils.flop_counter``) at the measured single-thread matmul peak.

``update - replay`` is what autograd, modules and Python add; ``replay - matmuls`` is what every other
kernel costs (element-wise passes, reductions, the optimiser). Since any implementation built on these
kernels pays at least ``matmuls``, ``bound / matmuls`` is the fraction of the bound the matmuls alone
allow. Nothing is asserted.

Run: ``python examples/benchmarks/bench_update_floor.py [--hidden 256 256] [--batch 256]``
"""

from __future__ import annotations

import argparse
import statistics
import time
import weakref
from dataclasses import dataclass
from typing import Any

import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils._pytree import tree_flatten, tree_unflatten

from bench_throughput import filled_agent, matmul_peak

MATMULS = {"aten.mm", "aten.addmm", "aten.bmm", "aten.baddbmm"}


class _Ref:
    """A recorded input: an external tensor (``node`` None, index ``i`` into the externals) or output ``i``
    of recorded call ``node``."""

    __slots__ = ("node", "i")

    def __init__(self, node: int | None, i: int) -> None:
        self.node, self.i = node, i


class Recorder(TorchDispatchMode):
    """Records ATen calls with the provenance of every tensor argument."""

    def __init__(self) -> None:
        super().__init__()
        self.calls: list[tuple[Any, Any, Any]] = []  # (op, flat args with _Ref for tensors, tree spec)
        self.externals: list[torch.Tensor] = []
        self._where: dict[int, _Ref] = {}
        self.external_of: dict[int, int] = {}  # id of an external tensor -> its index

    def _ref(self, t: torch.Tensor) -> _Ref:
        ref = self._where.get(id(t))
        if ref is None:
            ref = self._where[id(t)] = _Ref(None, len(self.externals))
            self.external_of[id(t)] = len(self.externals)
            self.externals.append(t.detach().clone())
            self._forget_when_freed(t)
        return ref

    def _forget_when_freed(self, t: torch.Tensor) -> None:
        # A freed tensor's id() may be reused, so its entry goes with it. The recorder must not keep the
        # tensors alive itself: autograd copies a gradient that is referenced elsewhere instead of taking
        # it, and the recording would hold copies the update does not make.
        weakref.finalize(t, self._where.pop, id(t), None)

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if str(func.overloadpacket).startswith("profiler."):
            return func(*args, **kwargs)  # the optimiser's record_function markers: no kernel
        # inputs first: an in-place call (the optimiser's) must not change an external before it is copied
        flat, spec = tree_flatten((args, kwargs))
        flat = [self._ref(x) if isinstance(x, torch.Tensor) else x for x in flat]
        out = func(*args, **kwargs)
        node = len(self.calls)
        self.calls.append((func, flat, spec))
        for i, t in enumerate(tree_flatten(out)[0]):
            if isinstance(t, torch.Tensor):
                self._where[id(t)] = _Ref(node, i)  # an in-place op's output is its input, now this call's
                self._forget_when_freed(t)
        return out


class Replay:
    """The recorded calls as a chain of kernels on fresh copies of the external tensors.

    Arguments are pre-resolved into one flat value table (externals first, then every call's tensor outputs in
    order), so that the loop does little more than index it; ``run(empty=True)`` runs the same loop with a
    no-op in place of each kernel, to subtract the loop's own cost."""

    def __init__(self, rec: Recorder) -> None:
        self.values: list[Any] = [t.clone() for t in rec.externals]
        self.plan = []
        # one pass in recording order places each call's tensor outputs in the table (and applies the update
        # once); a call's inputs are outputs of earlier calls, whose slots are known by then
        for func, flat, spec in rec.calls:
            idx = [(x.i if x.node is None else self.plan[x.node][5] + x.i) if isinstance(x, _Ref) else None
                   for x in flat]
            simple = tree_unflatten(list(range(len(flat))), spec) == (tuple(range(len(flat))), {})
            args, kwargs = self._args(flat, idx, spec, simple)
            outs = [t for t in tree_flatten(func(*args, **kwargs))[0] if isinstance(t, torch.Tensor)]
            self.plan.append((func, flat, idx, spec, simple, len(self.values), len(outs)))
            self.values.extend(outs)
        self.names = [str(func.overloadpacket) for func, *_ in self.plan]

    def _args(self, flat, idx, spec, simple):
        vals = self.values
        leaves = [x if j is None else vals[j] for x, j in zip(flat, idx)]
        if simple:  # (args tuple, {}) of leaves: skip the pytree
            return leaves, {}
        return tree_unflatten(leaves, spec)

    def run(self, only: set[str] | None = None, empty: bool = False) -> None:
        vals = self.values
        for (func, flat, idx, spec, simple, at, n), name in zip(self.plan, self.names):
            if only is not None and name not in only:
                continue
            args, kwargs = self._args(flat, idx, spec, simple)
            if empty:
                continue
            out = func(*args, **kwargs)
            if n == 1 and isinstance(out, torch.Tensor):
                vals[at] = out
            elif n:
                vals[at:at + n] = [t for t in tree_flatten(out)[0] if isinstance(t, torch.Tensor)]


def build(hidden: tuple[int, ...], batch: int):
    """An agent on the 20 Hz racing task with a filled buffer, and one sampled batch as tensors."""
    agent = filled_agent(hidden, batch)
    b = agent.buffer.sample(batch, agent.rng)
    t = lambda x: torch.as_tensor(x, dtype=torch.float32)  # noqa: E731
    tensors = (t(b["obs"]), t(b["action"]), t(agent.batch_reward(b)), t(agent.discount(b["duration"])),
               t(b["terminated"]), t(b["next_obs"]))
    return agent, tensors


def per_call(fn, reps: int) -> float:
    t0 = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t0) / reps


@dataclass(frozen=True)
class Floor:
    """Per-update figures (seconds, medians over blocks) of :func:`measure`."""

    hidden: tuple[int, ...]
    batch: int
    calls: int  # ATen calls in one update
    matmul_calls: int
    gflop: float
    peak_gflops: float  # single-thread float32 matmul peak
    replay_error: float  # max |parameter difference| between the replay's first pass and the update
    update: float
    replay: float  # the chained kernels, the replay loop's own cost taken off
    matmuls: float

    @property
    def bound(self) -> float:
        return self.gflop / self.peak_gflops

    def report(self) -> str:
        ms = lambda x: f"{x * 1e3:7.3f} ms"  # noqa: E731
        u = self.update
        return "\n".join([
            f"hidden {list(self.hidden)}, batch {self.batch}: {self.calls} ATen calls per update, "
            f"{self.matmul_calls} of them matmuls; {self.gflop:.3f} GFLOP; matmul peak {self.peak_gflops:.1f} "
            f"GFLOP/s; the replay reproduces the update's parameters to {self.replay_error:.1e}",
            f"  update   {ms(u)}",
            f"  replay   {ms(self.replay)}   (all its kernels, chained)",
            f"  matmuls  {ms(self.matmuls)}   (its matmul kernels alone)",
            f"  bound    {ms(self.bound)}   (its FLOPs at the matmul peak)",
            f"  autograd, modules and Python: {ms(u - self.replay)} ({(u - self.replay) / u:.0%} of the update)",
            f"  other kernels and dispatch:   {ms(self.replay - self.matmuls)} ({(self.replay - self.matmuls) / u:.0%})",
            f"  matmul kernels:               {ms(self.matmuls)} ({self.matmuls / u:.0%}); they alone reach "
            f"{self.bound / self.matmuls:.0%} of the bound, the update {self.bound / u:.0%}",
        ])


def measure(hidden: tuple[int, ...] = (64, 64), batch: int = 256, reps: int = 50, blocks: int = 10,
            peak_gflops: float | None = None) -> tuple[Floor, Replay]:
    """Record one real update, replay it, and time update, replay and matmuls in interleaved blocks."""
    from torch.utils.flop_counter import FlopCounterMode

    agent, data = build(hidden, batch)
    sac = agent.learner
    for _ in range(20):
        sac.update(*data)
    with FlopCounterMode(display=False) as counter:
        sac.update(*data)
    gen = sac.generator.get_state()
    rec = Recorder()
    with rec:
        sac.update(*data)
    sac.generator.set_state(gen)  # the replay's first pass draws the recorded update's noise again
    replay = Replay(rec)
    # validity: that first pass must have applied the recorded update to its copies of the parameters
    params = [*sac.actor.parameters(), *sac.critic.parameters(), *sac.critic_target.parameters()]
    error = max(float((replay.values[rec.external_of[id(q)]] - q.detach()).abs().max()) for q in params)
    timers = {"update": lambda: sac.update(*data), "replay": replay.run,
              "matmuls": lambda: replay.run(only=MATMULS), "loop": lambda: replay.run(empty=True),
              "loop_matmuls": lambda: replay.run(only=MATMULS, empty=True)}
    times: dict[str, list[float]] = {k: [] for k in timers}
    for _ in range(blocks):  # interleaved: this machine's speed drifts
        for k, fn in timers.items():
            times[k].append(per_call(fn, reps))
    # the replay loop's own cost (argument look-ups) is not the kernels': take it off, block by block, each
    # pass its own (the matmul pass looks up the arguments of 28 calls, not of all)
    for k, loop in (("replay", times.pop("loop")), ("matmuls", times.pop("loop_matmuls"))):
        times[k] = [t - e for t, e in zip(times[k], loop)]
    med = {k: statistics.median(v) for k, v in times.items()}
    floor = Floor(hidden, batch, len(rec.calls), sum(n in MATMULS for n in replay.names),
                  float(counter.get_total_flops()) / 1e9, peak_gflops if peak_gflops is not None else matmul_peak(),
                  error, med["update"], med["replay"], med["matmuls"])
    return floor, replay


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--reps", type=int, default=50, help="updates per timed block")
    p.add_argument("--blocks", type=int, default=10)
    p.add_argument("--per-matmul", action="store_true", help="also time each matmul call alone")
    args = p.parse_args()
    torch.set_num_threads(1)
    floor, replay = measure(tuple(args.hidden), args.batch, args.reps, args.blocks)
    print(floor.report())
    if args.per_matmul:
        print_matmuls(replay, args.reps)


def print_matmuls(replay: Replay, reps: int) -> None:
    """Each matmul call of the update alone: operand shapes and strides, time and GFLOP/s."""
    from torch.utils.flop_counter import FlopCounterMode

    print("  each matmul alone (median of 5 blocks):")
    for (func, flat, idx, spec, simple, at, n), name in zip(replay.plan, replay.names):
        if name not in MATMULS:
            continue
        a, kw = replay._args(flat, idx, spec, simple)
        with FlopCounterMode(display=False) as c:
            func(*a, **kw)
        t = statistics.median(per_call(lambda: func(*a, **kw), reps) for _ in range(5))
        ops = ", ".join(f"{tuple(x.shape)}/{tuple(x.stride())}" for x in a if isinstance(x, torch.Tensor))
        print(f"    {name:13s} {ops:60s} {t * 1e6:8.1f} us {c.get_total_flops() / t / 1e9:6.1f} GFLOP/s")


if __name__ == "__main__":
    main()
