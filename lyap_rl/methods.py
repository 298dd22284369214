"""A method's name: an algorithm, optionally a labelled variant of it, optionally its trained actor.

``ALGO[@LABEL][~actor]``: ``"moseac"``, ``"moseac@lr1e-4"`` (a sweep's variant of MOSEAC with its own
settings), ``"moseac~actor"`` (the report's record of the trained actor of an ``eval_actor`` run, beside the
policy average the run deploys). Every part of the library that reads a method name (the sweep's plan, the
report's records, tables and prose) parses it here.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

ACTOR = "~actor"  # suffix of the trained actor's record of a TrainConfig.eval_actor run (no best checkpoint)
_ALGO = r"[a-z][a-z0-9_]*"
_LABEL = r"[A-Za-z0-9_.=+-]+"
_METHOD = re.compile(rf"(?P<algo>{_ALGO})(?:@(?P<label>{_LABEL}))?(?P<actor>{re.escape(ACTOR)})?")


@dataclass(frozen=True)
class Method:
    """A parsed method name; ``str(Method.parse(s)) == s`` for every valid ``s``.

    Attributes
    ----------
    algo
        The algorithm (a name of :data:`lyap_rl.config.ALGORITHMS` in a valid sweep).
    label
        The variant's label (letters, digits or ``_.=+-``), or None for the algorithm's own settings.
    actor
        Whether this is the trained actor's record of a run that deploys a policy average.
    """

    algo: str
    label: str | None = None
    actor: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.algo, str) or not re.fullmatch(_ALGO, self.algo):
            raise ValueError(f"method: the algorithm must be lower-case letters, digits or _, got {self.algo!r}")
        if self.label is not None and (not isinstance(self.label, str) or not re.fullmatch(_LABEL, self.label)):
            raise ValueError(f"method: a variant label (after @) must be letters, digits or _.=+-, got {self.label!r}")

    @classmethod
    def parse(cls, text: str) -> Method:
        """``"ALGO[@LABEL][~actor]"`` as a :class:`Method`; a one-line ValueError naming the text otherwise."""
        m = _METHOD.fullmatch(text) if isinstance(text, str) else None
        if m is None:
            raise ValueError(f"method {text!r}: must be ALGO, ALGO@LABEL or either with {ACTOR} (a label is "
                             "letters, digits or _.=+-)")
        return cls(m["algo"], m["label"], m["actor"] is not None)

    def __str__(self) -> str:
        return self.algo + (f"@{self.label}" if self.label is not None else "") + (ACTOR if self.actor else "")

    @property
    def deployed(self) -> Method:
        """The method whose run this record belongs to (itself, or the policy average of an actor's record)."""
        return Method(self.algo, self.label)

    @property
    def trained_actor(self) -> Method:
        """The record of this method's trained actor."""
        return Method(self.algo, self.label, True)


def method_algo(method: str) -> str:
    """The algorithm of a method name: ``"moseac@lr1e-4"`` -> ``"moseac"``."""
    return Method.parse(method).algo
