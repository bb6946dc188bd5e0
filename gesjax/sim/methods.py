"""The registry of gesture kinds and methods, and what the human shows each step.

A gesture kind is one ``GestureKind`` record (its name, its synthesiser and the recorded
clips it is drawn from when a bank stands in for synthesis); a method is one ``Method``
record (its name, the kind shown while the agent faces the target and the kind shown while it
heads away, and whether the paper has it). Kind ids (``gesture_spec``'s ``kind``; 0 is
``NO_GESTURE``) and method ids (``EnvState.method``, baked into checkpoints) are positions in
registration order. The paper's methods:

- baseline: nothing (the zeros gesture);
- referencing: the episode's pointing gesture at the target, every step;
- intervention: the episode's rejective gesture while the agent heads more than 90° away
  from the target (the angle between its heading and the bearing from the agent to the
  target), else nothing;
- referencing+intervention: rejective while heading away, pointing otherwise.

Two more, not the paper's, are seen rather than sent (``Method.visual``): the articulated
human in the scene (``EnvConfig.human = "articulated"``) performs what referencing /
intervention show, and the observation carries no gesture (its gesture spec is all zeros,
``observed_spec``), so the agent has only its RGB-D view of the human and the human's pose:

- referencing-visual: the human points at the target every step;
- intervention-visual: the human makes its rejective gesture while the agent heads away.

``register_kind`` and ``register_method`` add more from any module; ``METHODS`` and
``PAPER_METHODS`` are live views of the registry, so that commands that validate against
them see a method registered in the same process.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from gesjax.gestures import intervention, reference
from gesjax.sim import human
from gesjax.sim.recorded import load_recorded, recorded_pointing, recorded_rejective

#: The recorded clip sets a bank holds, each with how a clip of it is drawn for an episode
#: (bank tables, gesture key, gesture spec) -> float32[100, 95].
CLIP_SETS = {
    "pointing": lambda rec, key, spec: recorded_pointing(rec, key, spec["target"]),
    "rejective": lambda rec, key, spec: recorded_rejective(rec, key, spec["gesture_id"]),
}


@dataclass(frozen=True)
class GestureKind:
    """One kind of gesture: ``synthesise(key, persona, spec) -> float32[100, 95]`` makes the
    episode's gesture (``key`` uint32[2], ``spec`` the step's ``gesture_spec``); ``clips`` names
    the recorded clip set (``CLIP_SETS``) a bank must hold for it, and ``from_bank(rec, key,
    spec)`` draws it from a bank (None: that clip set's draw)."""

    name: str
    synthesise: Callable
    clips: str
    from_bank: Callable | None = None

    def draw(self, recorded, key, persona, spec):
        """The episode's gesture of this kind: synthesised, or from ``recorded`` when given."""
        if recorded is None:
            return self.synthesise(key, persona, spec)
        return (self.from_bank or CLIP_SETS[self.clips])(recorded, key, spec)


@dataclass(frozen=True)
class Method:
    """One method: the gesture kind (a registered name, or None for nothing) shown while the
    agent faces the target and while it heads away from it; ``paper``: one of the paper's;
    ``visual``: the kind is only performed by the articulated human in the agent's view,
    never placed in the observation (an env of such a method needs the articulated human)."""

    name: str
    facing: str | None
    away: str | None
    paper: bool = False
    visual: bool = False


_KINDS: dict[str, GestureKind] = {}
_METHODS: dict[str, Method] = {}
_BUILTIN: set[str] = set()


class _Names(Sequence):
    """The names of a registry table in registration order (optionally filtered), read at
    each use; compares and hashes as the tuple of its names."""

    def __init__(self, table: dict, keep=lambda record: True):
        self._table, self._keep = table, keep

    def _names(self) -> tuple[str, ...]:
        return tuple(n for n, r in self._table.items() if self._keep(r))

    def __getitem__(self, i):
        return self._names()[i]

    def __len__(self):
        return len(self._names())

    def __eq__(self, other):
        return isinstance(other, (tuple, _Names)) and self._names() == tuple(other)

    def __hash__(self):
        return hash(self._names())

    def __repr__(self):
        return repr(self._names())


#: Every registered method's name, in the order of its integer id.
METHODS = _Names(_METHODS)
#: The methods of the paper, in id order (what its reproduction trains and tabulates).
PAPER_METHODS = _Names(_METHODS, lambda m: m.paper)
#: Every registered gesture kind's name, in the order of its id (1, 2, ...).
KINDS = _Names(_KINDS)
NO_GESTURE = 0


def register_kind(kind: GestureKind) -> int:
    """Add a gesture kind; returns its id. A taken name or an unknown clip set is an error."""
    if kind.name in _KINDS:
        raise ValueError(f"gesture kind {kind.name!r} is already registered")
    if kind.clips not in CLIP_SETS:
        raise ValueError(f"gesture kind {kind.name!r}: unknown clip set {kind.clips!r}; "
                         f"expected one of {tuple(CLIP_SETS)}")
    _KINDS[kind.name] = kind
    return kind_id(kind.name)


def register_method(method: Method) -> int:
    """Add a method; returns its id. A taken name or an unregistered kind is an error."""
    if method.name in _METHODS:
        raise ValueError(f"method {method.name!r} is already registered")
    for kind in (method.facing, method.away):
        if kind is not None and kind not in _KINDS:
            raise ValueError(f"method {method.name!r}: unknown gesture kind {kind!r}; "
                             f"expected one of {tuple(_KINDS)} or None")
    _METHODS[method.name] = method
    return method_id(method.name)


def unregister(name: str) -> None:
    """Remove a method or gesture kind added by ``register_*`` (the last registered of its
    table, so that no other id moves; a kind no method shows). The built-ins stay."""
    table = _METHODS if name in _METHODS else _KINDS
    if name in _BUILTIN or name not in table:
        raise ValueError(f"{name!r} is not a registered method or kind that can be removed")
    if name != list(table)[-1]:
        raise ValueError(f"{name!r} is not the last registered: removing it would renumber others")
    if table is _KINDS and any(name in (m.facing, m.away) for m in _METHODS.values()):
        raise ValueError(f"gesture kind {name!r} is shown by a registered method")
    del table[name]


def kind_id(name: str | None) -> int:
    """The id of a registered gesture kind (NO_GESTURE for None)."""
    if name is None:
        return NO_GESTURE
    if name not in _KINDS:
        raise ValueError(f"unknown gesture kind {name!r}; expected one of {tuple(_KINDS)}")
    return 1 + list(_KINDS).index(name)


def kind_of(kid: int) -> GestureKind:
    """The record of gesture kind id ``kid`` (not NO_GESTURE)."""
    kinds = list(_KINDS.values())
    if not 1 <= kid <= len(kinds):
        raise ValueError(f"unknown gesture kind id {kid}; expected 1 to {len(kinds)}")
    return kinds[kid - 1]


def method_id(name: str) -> int:
    """The integer id of a registered method."""
    if name not in _METHODS:
        raise ValueError(f"unknown method {name!r}; expected one of {tuple(_METHODS)}")
    return list(_METHODS).index(name)


def method_of_id(mid: int) -> Method:
    """The record of method id ``mid``."""
    methods = list(_METHODS.values())
    if isinstance(mid, bool) or not 0 <= int(mid) < len(methods):
        raise ValueError(f"unknown method id {mid}; expected 0 to {len(methods) - 1}")
    return methods[int(mid)]


def heading_away(agent_xy, agent_yaw, target_xy):
    """True where the angle between the heading and the bearing to the target exceeds 90°
    (the heading vector and the agent→target vector have a negative dot product)."""
    d = target_xy - agent_xy
    return jnp.cos(agent_yaw) * d[0] + jnp.sin(agent_yaw) * d[1] < 0


def gesture_kind(method_id, away):
    """The kind id shown this step (NO_GESTURE for none), by the method's record;
    ``method_id`` may be a traced int (an env whose batch trains several methods keeps each
    env's method in its state). A concrete unknown id is an error."""
    if isinstance(method_id, (int, np.integer)):
        method_of_id(method_id)
    methods = list(_METHODS.values())
    facing = jnp.asarray([kind_id(m.facing) for m in methods], jnp.int32)
    when_away = jnp.asarray([kind_id(m.away) for m in methods], jnp.int32)
    method_id = jnp.asarray(method_id, jnp.int32)
    return jnp.where(jnp.asarray(away, bool), when_away[method_id], facing[method_id])


def kinds_shown(method_ids) -> tuple[int, ...]:
    """The kind ids any of these methods (an id or a sequence of ids, static) can ever show,
    in kind id order: which synthesisers must run."""
    ids = (method_ids,) if isinstance(method_ids, (int, np.integer)) else tuple(method_ids)
    shown = {kind_id(k) for i in ids for k in (method_of_id(i).facing, method_of_id(i).away)}
    return tuple(sorted(shown - {NO_GESTURE}))


def kinds_observed(method_ids) -> tuple[int, ...]:
    """The kind ids whose values an observation of these methods (an id or a sequence of
    ids, static) can carry: ``kinds_shown`` of the methods that are not ``visual``."""
    ids = (method_ids,) if isinstance(method_ids, (int, np.integer)) else tuple(method_ids)
    return kinds_shown([i for i in ids if not method_of_id(i).visual])


def visual_methods(names) -> tuple[str, ...]:
    """The ``visual`` methods among method names, in the order given (unknown names are left
    to the caller's own check)."""
    return tuple(n for n in names if n in _METHODS and _METHODS[n].visual)


def observed_spec(spec: dict, method_id) -> dict:
    """The gesture spec an observation carries under ``method_id`` (may be traced): the spec
    itself, or every field zero for a ``visual`` method, whose gesture only the human in the
    scene shows (a zero spec shows no gesture: ``kind`` NO_GESTURE, ``visible`` 0)."""
    visual = jnp.asarray([m.visual for m in _METHODS.values()])[jnp.asarray(method_id, jnp.int32)]
    return {k: jnp.where(visual, jnp.zeros_like(v), v) for k, v in spec.items()}


def load_bank_for(path, kinds) -> object:
    """The recorded bank at ``path`` as env tables (``sim.recorded.load_recorded``), checked to
    hold the clip sets of these kind ids; a ValueError naming the file otherwise."""
    clips = {kind_of(k).clips for k in kinds}
    return load_recorded(path, "pointing" in clips, "rejective" in clips)


def gesture_spec(method_id: int, episode, target_pos, agent_xy, agent_yaw) -> dict:
    """The compact record of this step's gesture: ``kind`` int32, ``visible`` float32 (1 when
    a gesture is shown), ``persona`` int32, ``key`` uint32[2], ``target`` float32[3] (the
    target in the human's frame), ``gesture_id`` int32."""
    kind = gesture_kind(method_id, heading_away(agent_xy, agent_yaw, target_pos[:2]))
    return {
        "kind": kind,
        "visible": (kind != NO_GESTURE).astype(jnp.float32),
        "persona": jnp.asarray(episode.persona, jnp.int32),
        "key": jnp.asarray(episode.gesture_key, jnp.uint32),
        "target": human.to_human_frame(target_pos, episode.human_xy,
                                       episode.human_yaw).astype(jnp.float32),
        "gesture_id": jnp.asarray(episode.gesture_id, jnp.int32),
    }


def _pointing(key, persona, spec):
    return reference(key, persona, spec["target"])


def _rejective(key, persona, spec):
    return intervention(key, persona, spec["gesture_id"])


POINTING = register_kind(GestureKind("pointing", _pointing, clips="pointing"))
REJECTIVE = register_kind(GestureKind("rejective", _rejective, clips="rejective"))
BASELINE = register_method(Method("baseline", facing=None, away=None, paper=True))
REFERENCING = register_method(Method("referencing", facing="pointing", away="pointing", paper=True))
INTERVENTION = register_method(Method("intervention", facing=None, away="rejective", paper=True))
REFERENCING_INTERVENTION = register_method(
    Method("referencing+intervention", facing="pointing", away="rejective", paper=True))
REFERENCING_VISUAL = register_method(
    Method("referencing-visual", facing="pointing", away="pointing", visual=True))
INTERVENTION_VISUAL = register_method(
    Method("intervention-visual", facing=None, away="rejective", visual=True))
_BUILTIN.update(_KINDS, _METHODS)
