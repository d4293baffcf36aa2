"""The edit-command language of ``hmtt-annotate apply``: one command per line.

A script is plain text; ``#`` starts a comment, blank lines are skipped, words are split
like a POSIX shell (quotes group words). Every line is one edit, written exactly like the
matching ``hmtt-annotate`` subcommand without the annotation file::

    # fix the id switch at frame 120 and fill the gap left by the deleted frames
    swap 3 4 120
    set-region 3 80 ellipse 120.5 88 60 24 90     # cx cy major minor angle(degrees)
    set-region 3 90 box 100 60 24 60               # x y w h
    occlude 3 95-99 --region "100,60 124,60 124,90 100,90"
    interpolate 3 --frames 80-90 --easing smooth

The whole script is checked before anything runs: an unknown command, a missing or
malformed argument is reported with the file and line. Applied commands that cannot be
done (no such target, a merge conflict …) are reported with the line too, and nothing of
the script is kept.

The same table of commands (:data:`COMMANDS`) builds the ``hmtt-annotate`` subcommands,
so a session's journal is itself a replayable script.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from hmtt.annotations import Annotation, Event, EventKind, Kind, attrs
from hmtt.annotate import edits
from hmtt.errors import AnnotationError, FormatError, HmttError
from hmtt.geometry import Box, Ellipse, Mask, Polygon

__all__ = ["Arg", "CommandSpec", "Command", "EditContext", "COMMANDS", "parse_line",
           "parse_script", "apply_commands", "command_from_raw", "parse_frames"]


# --------------------------------------------------------------------------- value parsers

def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise AnnotationError(f"expected an integer. Got {text!r}.") from None


def _nonneg_int(text: str) -> int:
    v = _int(text)
    if v < 0:
        raise AnnotationError(f"expected a non-negative integer. Got {text!r}.")
    return v


def _float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise AnnotationError(f"expected a number. Got {text!r}.") from None
    if not math.isfinite(v):
        raise AnnotationError(f"expected a finite number. Got {text!r}.")
    return v


def parse_frames(text: str) -> tuple[int, int]:
    """``"12"`` → ``(12, 12)``, ``"12-20"`` or ``"12:20"`` → ``(12, 20)`` (inclusive)."""
    a, sep, b = text.partition(":" if ":" in text else "-")
    if a == "" and sep:  # a negative number is not a frame
        raise AnnotationError(f"expected FRAME or FIRST-LAST. Got {text!r}.")
    try:
        first = int(a)
        last = int(b) if sep else first
    except ValueError:
        raise AnnotationError(f"expected FRAME or FIRST-LAST. Got {text!r}.") from None
    if first < 0:
        raise AnnotationError(f"frame numbers are non-negative. Got {text!r}.")
    if last < first:
        raise AnnotationError(f"frame range {text!r} ends before it starts.")
    return first, last


def _ids(text: str) -> tuple[int, ...]:
    if text.strip() in ("", "-"):
        return ()
    return tuple(_nonneg_int(t) for t in text.split(","))


def _point(text: str) -> tuple[float, float]:
    x, sep, y = text.partition(",")
    if not sep:
        raise AnnotationError(f"expected a point X,Y. Got {text!r}.")
    return (_float(x), _float(y))


def _polygon(text: str) -> Polygon:
    pts = [_point(t) for t in text.split()]
    if len(pts) < 3:
        raise AnnotationError(f"a polygon needs at least 3 points X,Y. Got {text!r}.")
    return Polygon(tuple(pts))


def _angle(text: str) -> float:
    """Degrees by default, radians with a ``rad`` suffix."""
    if text.endswith("rad"):
        return _float(text[:-3])
    return math.radians(_float(text[:-3] if text.endswith("deg") else text))


def _choice(*names: str) -> Callable[[str], str]:
    def conv(text: str) -> str:
        if text not in names:
            raise AnnotationError(f"expected one of {', '.join(names)}. Got {text!r}.")
        return text
    conv.choices = names  # type: ignore[attr-defined]
    return conv


def _kind(text: str) -> Kind:
    return Kind(_choice("single", "group")(text))


def _on_off(text: str) -> bool:
    return _choice("on", "off")(text) == "on"


def _attr_pair(text: str) -> tuple[str, str]:
    k, sep, v = text.partition("=")
    if not sep or not k:
        raise AnnotationError(f"expected NAME=VALUE. Got {text!r}.")
    return (k, v)


def _event_kind(text: str) -> EventKind:
    try:
        return EventKind(text)
    except ValueError:
        raise AnnotationError(f"unknown event kind {text!r}; known: "
                              f"{', '.join(k.value for k in EventKind)}.") from None


# --------------------------------------------------------------------------- command table

@dataclass(frozen=True)
class Arg:
    """One argument of a command.

    ``option`` arguments are written ``--name VALUE`` (``multi``: repeatable), ``flag``
    ones ``--name``; the others are positional, in order (``optional`` only at the end,
    ``rest`` collects every remaining positional word).
    """

    name: str
    help: str
    conv: Callable[[str], Any] = str
    option: bool = False
    flag: bool = False
    optional: bool = False
    rest: bool = False
    multi: bool = False
    default: Any = None
    metavar: str | None = None

    @property
    def choices(self) -> tuple[str, ...] | None:
        return getattr(self.conv, "choices", None)

    @property
    def dest(self) -> str:
        return self.name.replace("-", "_")


@dataclass(frozen=True)
class EditContext:
    """What a command may need besides the annotation.

    ``base_dir``: folder that relative file names (mask PNGs) are read from;
    ``sequence``: a callable returning the :class:`~hmtt.datasets.sequence.Sequence` the
    annotation belongs to (for ``propagate``), given the ``--sequence`` value or None;
    ``quiet``: no progress bars; ``notes``: commands append what they did (for the CLI).
    """

    base_dir: Path = Path(".")
    sequence: Callable[[str | None], Any] | None = None
    quiet: bool = True
    notes: list = field(default_factory=list)


@dataclass(frozen=True)
class CommandSpec:
    name: str
    help: str
    args: tuple[Arg, ...]
    run: Callable[[Annotation, dict, EditContext], Annotation]
    prepare: Callable[[dict], dict] | None = None  # extra checks / conversions at parse time
    example: str = ""

    def usage(self) -> str:
        words = [self.name]
        for a in self.args:
            mv = a.metavar or a.name.upper().replace("-", "_")
            if a.flag:
                words.append(f"[--{a.name}]")
            elif a.option:
                words.append(f"[--{a.name} {mv}]" + ("..." if a.multi else ""))
            elif a.rest:
                words.append(f"{mv}...")
            elif a.optional:
                words.append(f"[{mv}]")
            else:
                words.append(mv)
        return " ".join(words)


@dataclass(frozen=True)
class Command:
    """A parsed command: its spec, raw words (for the canonical text) and values."""

    spec: CommandSpec
    raw: dict = field(repr=False)
    values: dict = field(default_factory=dict)
    line: int | None = None
    source: str | None = None

    @property
    def name(self) -> str:
        return self.spec.name

    def text(self) -> str:
        """The canonical script line of this command."""
        words = self.spec.name.split()
        for a in self.spec.args:
            v = self.raw.get(a.dest)
            if v is None or v is False or v == [] or v == ():
                continue
            if a.flag:
                words.append(f"--{a.name}")
            elif a.option:
                for item in (v if a.multi else [v]):
                    words += [f"--{a.name}", str(item)]
            elif a.rest:
                words += [str(x) for x in v]
            else:
                words.append(str(v))
        return shlex.join(words)

    def where(self) -> str:
        parts = [p for p in (self.source, None if self.line is None else f"line {self.line}")
                 if p]
        return ", ".join(parts)

    def apply(self, ann: Annotation, ctx: EditContext) -> Annotation:
        try:
            return self.spec.run(ann, self.values, ctx)
        except HmttError as exc:
            where = self.where()
            prefix = f"{where} ({self.text()})" if where else self.text()
            raise AnnotationError(f"{prefix}: {exc}") from exc


def command_from_raw(name: str, raw: dict, *, line: int | None = None,
                     source: str | None = None) -> Command:
    """Build a :class:`Command` from raw strings keyed by argument ``dest`` (what argparse
    gives the CLI), converting and checking every value."""
    spec = COMMANDS.get(name)
    if spec is None:
        raise AnnotationError(f"unknown command {name!r}; known: {', '.join(sorted(COMMANDS))}.")
    values: dict[str, Any] = {}
    for a in spec.args:
        v = raw.get(a.dest)
        try:
            if a.flag:
                values[a.dest] = bool(v)
            elif v is None:
                values[a.dest] = [] if a.multi or a.rest else a.default
            elif a.multi or a.rest:
                values[a.dest] = [a.conv(x) for x in v]
            else:
                values[a.dest] = a.conv(v)
        except AnnotationError as exc:
            raise AnnotationError(f"{name}: {a.name}: {exc}") from None
    if spec.prepare is not None:
        try:
            values = spec.prepare(values)
        except AnnotationError as exc:
            raise AnnotationError(f"{name}: {exc}") from None
    return Command(spec, dict(raw), values, line, source)


def _tokens_to_raw(spec: CommandSpec, words: list[str]) -> dict:
    raw: dict[str, Any] = {}
    positional = [a for a in spec.args if not (a.option or a.flag)]
    by_opt = {f"--{a.name}": a for a in spec.args if a.option or a.flag}
    pos_words: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        if w.startswith("--") and len(w) > 2:
            a = by_opt.get(w)
            if a is None:
                known = ", ".join(sorted(by_opt)) or "none"
                raise AnnotationError(f"{spec.name}: unknown option {w} (options: {known}).")
            if a.flag:
                raw[a.dest] = True
                i += 1
                continue
            if i + 1 >= len(words):
                raise AnnotationError(f"{spec.name}: option {w} needs a value.")
            if a.multi:
                raw.setdefault(a.dest, []).append(words[i + 1])
            else:
                if a.dest in raw:
                    raise AnnotationError(f"{spec.name}: option {w} given twice.")
                raw[a.dest] = words[i + 1]
            i += 2
            continue
        pos_words.append(w)
        i += 1
    for a in positional:
        if a.rest:
            raw[a.dest] = pos_words
            pos_words = []
            break
        if not pos_words:
            if a.optional:
                break
            raise AnnotationError(f"{spec.name}: missing {a.metavar or a.name.upper()} "
                                  f"(usage: {spec.usage()}).")
        raw[a.dest] = pos_words.pop(0)
    if pos_words:
        raise AnnotationError(f"{spec.name}: unexpected word(s) {' '.join(pos_words)!r} "
                              f"(usage: {spec.usage()}).")
    return raw


def parse_line(text: str, *, line: int | None = None, source: str | None = None) -> Command | None:
    """Parse one script line (None for a blank or comment line)."""
    try:
        words = shlex.split(text, comments=True)
    except ValueError as exc:
        raise FormatError(f"cannot split the line: {exc}", path=source, line=line) from None
    if not words:
        return None
    name = words[0]
    # "event add" and friends are two words
    if name == "event" and len(words) > 1 and f"event {words[1]}" in COMMANDS:
        name, words = f"event {words[1]}", words[2:]
    else:
        words = words[1:]
    try:
        spec = COMMANDS.get(name)
        if spec is None:
            raise AnnotationError(f"unknown command {name!r}; known: "
                                  f"{', '.join(sorted(COMMANDS))}.")
        return command_from_raw(name, _tokens_to_raw(spec, words), line=line, source=source)
    except AnnotationError as exc:
        raise FormatError(str(exc), path=source, line=line) from None


def parse_script(text: str, *, source: str | None = None) -> list[Command]:
    """Parse a whole script; the first bad line raises :class:`FormatError` naming it."""
    out = []
    for n, line in enumerate(text.splitlines(), start=1):
        cmd = parse_line(line, line=n, source=source)
        if cmd is not None:
            out.append(cmd)
    return out


def apply_commands(ann: Annotation, commands: list[Command], ctx: EditContext) -> Annotation:
    """Apply commands in order; the first failure raises (naming its line) and the input
    annotation is untouched (it is immutable)."""
    for cmd in commands:
        ann = cmd.apply(ann, ctx)
    return ann


# --------------------------------------------------------------------------- the commands

_ID = Arg("id", "target id", _nonneg_int, metavar="ID")
_FRAME = Arg("frame", "frame number", _int, metavar="FRAME")
_FRAMES = Arg("frames", "frame or inclusive range FIRST-LAST", parse_frames, metavar="FRAMES")
_KIND = Arg("kind", "id namespace: single (default) or group", _kind, option=True,
            default=Kind.SINGLE)


def _prepare_region(v: dict) -> dict:
    shape, vals = v["shape"], v["values"]
    counts = {"ellipse": 5, "box": 4}
    if shape in counts:
        if len(vals) != counts[shape]:
            names = ("CX CY MAJOR MINOR ANGLE_DEG" if shape == "ellipse" else "X Y W H")
            raise AnnotationError(f"{shape} needs {counts[shape]} values {names}. "
                                  f"Got {len(vals)}.")
        if shape == "ellipse":
            cx, cy, a, b = (_float(x) for x in vals[:4])
            if a <= 0 or b <= 0:
                raise AnnotationError(f"ellipse needs MAJOR > 0 and MINOR > 0. Got {a}x{b}.")
            v["region"] = Ellipse.make(cx, cy, a, b, _angle(vals[4]))
        else:
            x, y, w, h = (_float(t) for t in vals)
            if w <= 0 or h <= 0:
                raise AnnotationError(f"box needs w > 0 and h > 0. Got {w}x{h}.")
            v["region"] = Box(x, y, w, h)
    elif shape == "polygon":
        v["region"] = _polygon(" ".join(vals))
    else:
        if len(vals) not in (1, 3):
            raise AnnotationError("mask needs FILE.png [X0 Y0] (the PNG is the whole image, "
                                  "or a crop placed at X0 Y0).")
        if not vals[0].lower().endswith(".png"):
            raise AnnotationError(f"mask files are PNG. Got {vals[0]!r}.")
        v["region"] = (vals[0], 0, 0) if len(vals) == 1 else (vals[0], _int(vals[1]),
                                                              _int(vals[2]))
    return v


def read_mask_png(path: Path, x0: int = 0, y0: int = 0) -> Mask:
    """A mask PNG (non-zero pixels inside) placed at ``(x0, y0)``."""
    import cv2
    import numpy as np

    data = path.read_bytes() if path.is_file() else None
    if data is None:
        raise AnnotationError(f"{path}: mask file not found.")
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise AnnotationError(f"{path}: not a readable PNG.")
    if img.ndim == 3:
        img = img[..., :3].max(axis=2) if img.shape[2] != 4 else img[..., 3]
    return Mask(x0, y0, img != 0).cropped()


def _run_region(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    shape, region, kind = v["shape"], v["region"], v["kind"]
    if shape == "ellipse":
        return edits.set_region(ann, v["id"], v["frame"], kind=kind, ellipse=region)
    if shape == "box":
        return edits.set_region(ann, v["id"], v["frame"], kind=kind, box=region)
    if shape == "polygon":
        return edits.set_region(ann, v["id"], v["frame"], kind=kind, polygon=region)
    name, x0, y0 = region
    p = Path(name)
    full = p if p.is_absolute() else ctx.base_dir / p
    mask = read_mask_png(full, x0, y0)
    return edits.set_region(ann, v["id"], v["frame"], kind=kind, mask=mask, mask_file=name,
                            mask_xy=(x0, y0))


def _note_promoted(before: Annotation, after: Annotation, v: dict, ctx: EditContext) -> None:
    old = next((r for r in before.records_at(v["frame"], v["kind"])
                if r.target_id == v["id"]), None)
    if old is not None and not old.keyframe and after is not before:
        who = "group" if v["kind"] == Kind.GROUP else "target"
        ctx.notes.append(f"frame {v['frame']} of {who} {v['id']} was {old.source.value}: it "
                         "is now a keyframe, so interpolating again keeps its parts")


def _run_set_part(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    out = edits.set_part(ann, v["id"], v["frame"], v["name"], v["x"], v["y"], kind=v["kind"])
    _note_promoted(ann, out, v, ctx)
    return out


def _run_remove_part(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    out = edits.remove_part(ann, v["id"], v["frame"], v["name"], kind=v["kind"])
    _note_promoted(ann, out, v, ctx)
    return out


def _run_event_add(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    e = Event(v["event_kind"], v["frame"], tuple(v["targets"] or ()),
              tuple(v["partners"] or ()), v["group"], v["end"], attrs(v["attr"]))
    return edits.add_event(ann, e)


def _event_selector(v: dict) -> dict:
    return dict(index=v["index"], kind=v["event_kind"], frame=v["frame"],
                targets=v["targets"])


def _run_event_edit(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    changes: dict[str, Any] = {}
    if v["set_kind"] is not None:
        changes["kind"] = v["set_kind"]
    if v["set_frame"] is not None:
        changes["frame"] = v["set_frame"]
    if v["set_end"] is not None:
        changes["end_frame"] = None if v["set_end"] < 0 else v["set_end"]
    if v["set_targets"] is not None:
        changes["targets"] = v["set_targets"]
    if v["set_partners"] is not None:
        changes["partners"] = v["set_partners"]
    if v["set_group"] is not None:
        changes["group"] = None if v["set_group"] < 0 else v["set_group"]
    if v["set_attr"]:
        i = edits.find_events(ann, **_event_selector(v))
        base = dict(ann.events[i[0]].attributes) if len(i) == 1 else {}
        base.update(dict(v["set_attr"]))
        changes["attributes"] = attrs({k: val for k, val in base.items() if val != ""})
    return edits.edit_event(ann, changes, **_event_selector(v))


def _require_selector(v: dict) -> dict:
    if v["index"] is None and v["event_kind"] is None and v["frame"] is None:
        raise AnnotationError("select the event with --index, or KIND and --frame "
                              "(and --targets).")
    return v


def _run_interpolate(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    from hmtt.annotate.interpolate import InterpolationConfig, interpolate, skipped_gaps

    cfg = InterpolationConfig(easing=v["easing"], max_gap=v["max_gap"])
    sel = dict(target_id=v["id"], frames=v["frames"], kind=v["kind"], config=cfg)
    out = interpolate(ann, **sel)
    before = {(r.frame, r.kind, r.target_id): r for r in ann.records}
    made = sum(1 for r in out.records if before.get((r.frame, r.kind, r.target_id)) != r)
    ctx.notes.append(f"interpolate: {made} record(s) generated")
    for g in skipped_gaps(ann, **sel):
        why = []
        if g.absent:
            why.append(f"{len(g.absent)} of its frames (from {g.absent[0]}) are marked absent"
                       f" (clear with: outside {g.target_id} {g.first}-{g.last} --clear"
                       + (" --kind group" if g.kind == Kind.GROUP else "") + ")")
        if g.too_long:
            why.append(f"it is longer than --max-gap {cfg.max_gap}")
        ctx.notes.append(f"interpolate: {edits._name(g.kind, g.target_id)} frames {g.first}-{g.last} "
                         f"left empty: {' and '.join(why)}")
    return out


def _propagation_tracker(text: str) -> str:
    from hmtt.annotate.propagate import TRACKERS

    if text not in TRACKERS:
        raise AnnotationError(f"unknown propagation tracker {text!r}; valid: {', '.join(TRACKERS)}")
    return text


def _run_propagate(ann: Annotation, v: dict, ctx: EditContext) -> Annotation:
    from hmtt.annotate.propagate import PropagationConfig, propagate

    if ctx.sequence is None:
        raise AnnotationError("propagate needs the sequence's frames (none available here).")
    seq = ctx.sequence(v["sequence"])
    cfg = PropagationConfig(min_confidence=v["min_confidence"], tracker=v["tracker"])
    report: list = []
    out = propagate(ann, seq, v["id"], v["frame"], v["count"], kind=v["kind"],
                    backward=v["backward"], config=cfg, quiet=ctx.quiet, report=report)
    r = report[0]
    span = f" ({min(r.frames)}-{max(r.frames)})" if r.frames else ""
    ctx.notes.append(f"propagate {v['id']}: {len(r.frames)} frame(s){span}, stopped: {r.stopped}")
    return out


def _positive_int(text: str) -> int:
    v = _int(text)
    if v <= 0:
        raise AnnotationError(f"expected a positive integer. Got {text!r}.")
    return v


def _unit_float(text: str) -> float:
    v = _float(text)
    if not 0.0 <= v <= 1.0:
        raise AnnotationError(f"expected a number in [0, 1]. Got {text!r}.")
    return v


def _specs() -> dict[str, CommandSpec]:
    S = CommandSpec
    specs = [
        S("add-target", "declare a new target (a person, or a group with --kind group)",
          (Arg("id", "target id (default: the next free one)", _nonneg_int, optional=True,
               metavar="ID"),
           _KIND, Arg("label", "free label (class or name)", option=True),
           Arg("members", "group members, comma-separated single ids", _ids, option=True),
           Arg("attr", "free attribute NAME=VALUE", _attr_pair, option=True, multi=True)),
          lambda a, v, c: edits.add_target(a, v["id"], kind=v["kind"], label=v["label"] or "",
                                           members=v["members"] or (),
                                           attributes=dict(v["attr"])),
          example="add-target 3 --label person"),
        S("set-region", "set a target's region at a frame (a manual keyframe): ellipse CX CY "
          "MAJOR MINOR ANGLE_DEG | box X Y W H | polygon X,Y X,Y X,Y... | mask FILE.png [X0 Y0]",
          (_ID, _FRAME, Arg("shape", "ellipse, box, polygon or mask",
                            _choice("ellipse", "box", "polygon", "mask")),
           Arg("values", "the shape's numbers (ellipse angle in degrees, 'rad' suffix for "
               "radians), polygon points X,Y or the mask file", rest=True, metavar="VALUE"),
           _KIND),
          _run_region, _prepare_region, example="set-region 3 120 ellipse 100 80 60 24 90"),
        S("delete", "delete a target's records (in FRAMES, or all of them)",
          (_ID, Arg("frames", "frame or range FIRST-LAST (default: every frame)", parse_frames,
                    optional=True, metavar="FRAMES"), _KIND),
          lambda a, v, c: edits.delete_records(a, v["id"], v["frames"], kind=v["kind"]),
          example="delete 3 120-130"),
        S("delete-target", "remove a target, its records and its mentions in events",
          (_ID, _KIND), lambda a, v, c: edits.delete_target(a, v["id"], kind=v["kind"])),
        S("relabel", "set a target's label", (_ID, Arg("label", "the new label"), _KIND),
          lambda a, v, c: edits.relabel(a, v["id"], v["label"], kind=v["kind"])),
        S("renumber", "give a target a new unused id",
          (_ID, Arg("new_id", "the new id", _nonneg_int, metavar="NEW_ID"), _KIND),
          lambda a, v, c: edits.renumber(a, v["id"], v["new_id"], kind=v["kind"])),
        S("merge", "merge target OTHER into KEEP",
          (Arg("keep", "the id that stays", _nonneg_int, metavar="KEEP"),
           Arg("other", "the id merged into it", _nonneg_int, metavar="OTHER"),
           Arg("prefer", "which record wins where both have one: keep or other",
               _choice("keep", "other"), option=True), _KIND),
          lambda a, v, c: edits.merge(a, v["keep"], v["other"], kind=v["kind"],
                                      prefer=v["prefer"])),
        S("split", "from FRAME on, give the target's records a new id",
          (_ID, _FRAME, Arg("new", "the new id (default: the next free one)", _nonneg_int,
                            option=True, metavar="NEW_ID"), _KIND),
          lambda a, v, c: edits.split(a, v["id"], v["frame"], new_id=v["new"], kind=v["kind"])),
        S("swap", "exchange two ids from FRAME on (fixes an id switch)",
          (Arg("a", "first id", _nonneg_int, metavar="A"),
           Arg("b", "second id", _nonneg_int, metavar="B"), _FRAME,
           Arg("until", "last frame to swap (default: the end)", _int, option=True,
               metavar="FRAME"), _KIND),
          lambda a, v, c: edits.swap(a, v["a"], v["b"], v["frame"], until=v["until"],
                                     kind=v["kind"]),
          example="swap 3 4 120"),
        S("occlude", "mark a target occluded in FRAMES, with the hidden region polygons",
          (_ID, _FRAMES, Arg("region", "hidden part as a quoted polygon \"X,Y X,Y X,Y ...\" "
                             "(repeatable)", _polygon, option=True, multi=True,
                             metavar="POLYGON"),
           Arg("hidden", "not visible at all (fully occluded)", flag=True), _KIND),
          lambda a, v, c: edits.set_occluded(a, v["id"], v["frames"], kind=v["kind"],
                                             regions=v["region"] or None, hidden=v["hidden"]),
          example='occlude 3 120-125 --region "100,60 124,60 124,90"'),
        S("visible", "mark a target fully visible in FRAMES (clears occlusion)",
          (_ID, _FRAMES, _KIND),
          lambda a, v, c: edits.set_visible(a, v["id"], v["frames"], kind=v["kind"])),
        S("set-part", "set a named point (head, feet ...) of a target at a frame",
          (_ID, _FRAME, Arg("name", "part name, e.g. head or feet"),
           Arg("x", "x in pixels", _float), Arg("y", "y in pixels", _float), _KIND),
          _run_set_part, example="set-part 3 120 head 101 52"),
        S("remove-part", "remove a named point of a target at a frame",
          (_ID, _FRAME, Arg("name", "part name"), _KIND),
          _run_remove_part),
        S("event add", "add an event",
          (Arg("event_kind", "event kind (" + ", ".join(k.value for k in EventKind) + ")",
               _event_kind, metavar="KIND"), _FRAME,
           Arg("targets", "single ids, comma-separated", _ids, option=True),
           Arg("partners", "partner ids, comma-separated", _ids, option=True),
           Arg("group", "group id", _nonneg_int, option=True),
           Arg("end", "last frame of an interval event", _int, option=True, metavar="FRAME"),
           Arg("attr", "free attribute NAME=VALUE", _attr_pair, option=True, multi=True)),
          _run_event_add, example="event add grouping 120 --targets 3,4 --group 0"),
        S("event edit", "change the one event selected by --index or KIND/--frame/--targets",
          (Arg("event_kind", "kind of the event to edit", _event_kind, optional=True,
               metavar="KIND"),
           Arg("index", "event number (0-based, as listed by 'hmtt-annotate log --events')",
               _nonneg_int, option=True),
           Arg("frame", "frame of the event to edit", _int, option=True),
           Arg("targets", "targets of the event to edit", _ids, option=True),
           Arg("set-kind", "new kind", _event_kind, option=True, metavar="KIND"),
           Arg("set-frame", "new frame", _int, option=True, metavar="FRAME"),
           Arg("set-end", "new end frame (-1: an instant)", _int, option=True, metavar="FRAME"),
           Arg("set-targets", "new targets", _ids, option=True, metavar="IDS"),
           Arg("set-partners", "new partners", _ids, option=True, metavar="IDS"),
           Arg("set-group", "new group (-1: none)", _int, option=True, metavar="ID"),
           Arg("set-attr", "set attribute NAME=VALUE (empty VALUE removes)", _attr_pair,
               option=True, multi=True, metavar="NAME=VALUE")),
          _run_event_edit, _require_selector,
          example="event edit grouping --frame 120 --set-frame 122"),
        S("event remove", "remove the one event selected by --index or KIND/--frame/--targets",
          (Arg("event_kind", "kind of the event", _event_kind, optional=True, metavar="KIND"),
           Arg("index", "event number (0-based)", _nonneg_int, option=True),
           Arg("frame", "frame of the event", _int, option=True),
           Arg("targets", "targets of the event", _ids, option=True)),
          lambda a, v, c: edits.remove_event(a, **_event_selector(v)), _require_selector),
        S("set-attr", "set a free attribute of the annotation, a target (--target) or its "
          "records (--target and --frames)",
          (Arg("name", "attribute name"), Arg("value", "attribute value"),
           Arg("target", "target id", _nonneg_int, option=True, metavar="ID"),
           Arg("frames", "frame or range of the records", parse_frames, option=True,
               metavar="FRAMES"), _KIND),
          lambda a, v, c: edits.set_attribute(a, v["name"], v["value"], target_id=v["target"],
                                              frames=v["frames"], kind=v["kind"])),
        S("unset-attr", "remove a free attribute (same selection as set-attr)",
          (Arg("name", "attribute name"),
           Arg("target", "target id", _nonneg_int, option=True, metavar="ID"),
           Arg("frames", "frame or range of the records", parse_frames, option=True,
               metavar="FRAMES"), _KIND),
          lambda a, v, c: edits.set_attribute(a, v["name"], None, target_id=v["target"],
                                              frames=v["frames"], kind=v["kind"])),
        S("keyframe", "mark records as keyframes (on) or replaceable by interpolation (off)",
          (_ID, _FRAMES, Arg("state", "on or off", _on_off, metavar="on|off"), _KIND),
          lambda a, v, c: edits.set_keyframe(a, v["id"], v["frames"], v["state"],
                                             kind=v["kind"])),
        S("accept", "accept reviewed tracker/interpolated records as manual keyframes",
          (_ID, Arg("frames", "frame or range (default: all)", parse_frames, optional=True,
                    metavar="FRAMES"), _KIND),
          lambda a, v, c: edits.accept(a, v["id"], v["frames"], kind=v["kind"])),
        S("outside", "mark a target absent (out of view) in FRAMES, deleting its records "
          "there; --clear removes the mark",
          (_ID, _FRAMES, Arg("clear", "remove the mark instead", flag=True), _KIND),
          lambda a, v, c: edits.mark_outside(a, v["id"], v["frames"], kind=v["kind"],
                                             clear=v["clear"])),
        S("interpolate", "fill the frames between keyframes (never overwriting keyframes; "
          "records marked interpolated)",
          (Arg("id", "target id (default: every target)", _nonneg_int, optional=True,
               metavar="ID"),
           Arg("frames", "only between keyframes inside this range", parse_frames,
               option=True, metavar="FRAMES"),
           Arg("easing", "linear (default), smooth, ease-in or ease-out",
               _choice("linear", "smooth", "ease-in", "ease-out"), option=True,
               default="linear"),
           Arg("max-gap", "do not fill gaps longer than this many frames (default: no limit)",
               _positive_int, option=True, metavar="N"), _KIND),
          _run_interpolate, example="interpolate 3 --frames 100-200 --easing smooth"),
        S("propagate", "track a target from its record at FRAME for COUNT frames with hmtt's "
          "appearance tracker (§5.5.4-5.5.6), stopping when confidence drops (records marked "
          "tracker)",
          (_ID, _FRAME, Arg("count", "number of frames", _positive_int, metavar="COUNT"),
           Arg("backward", "track towards earlier frames", flag=True),
           Arg("min-confidence", "stop below this confidence (default 0.75)", _unit_float,
               option=True, default=0.75, metavar="C"),
           Arg("sequence", "the sequence's frames (default: the one recorded by init)",
               option=True, metavar="SEQUENCE"),
           Arg("tracker", "appearance (default: feature selection + mean-shift bank) or "
               "meanshift (one RGB histogram)", _propagation_tracker, option=True,
               default="appearance", metavar="NAME"), _KIND),
          _run_propagate, example="propagate 3 120 25"),
    ]
    return {s.name: s for s in specs}


COMMANDS: dict[str, CommandSpec] = _specs()
"""Every edit command by name (``event add``, ``event edit``, ``event remove`` are two
words)."""
