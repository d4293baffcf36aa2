"""Property tests: any sequence of edits undoes exactly through the journal diffs, and a
command's canonical text parses back to the same command."""

from __future__ import annotations

import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hmtt.annotate import edits
from hmtt.annotate.codec import apply_diff, diff, invert_diff
from hmtt.annotate.script import COMMANDS, parse_line
from hmtt.errors import AnnotationError
from hmtt.geometry import Box, Polygon


ids = st.sampled_from([0, 1, 2, 3])
frames = st.integers(0, 12)


def _edit(draw):
    kind = draw(st.sampled_from(["swap", "split", "merge", "delete", "occlude", "visible",
                                 "region", "relabel", "part", "outside", "attr", "add"]))
    a, b, f = draw(ids), draw(ids), draw(frames)
    g = f + draw(st.integers(0, 4))
    fns = {
        "swap": lambda x: edits.swap(x, a, b, f),
        "split": lambda x: edits.split(x, a, f),
        "merge": lambda x: edits.merge(x, a, b, prefer=draw(st.sampled_from(["keep", "other"]))),
        "delete": lambda x: edits.delete_records(x, a, (f, g)),
        "occlude": lambda x: edits.set_occluded(x, a, (f, g), regions=[
            Polygon(((f, 0), (f + 5, 0), (f + 5, 5)))]),
        "visible": lambda x: edits.set_visible(x, a, (f, g)),
        "region": lambda x: edits.set_region(x, a, f, box=Box(f, a, 5 + a, 9)),
        "relabel": lambda x: edits.relabel(x, a, f"l{f}"),
        "part": lambda x: edits.set_part(x, a, f, "head", f, a),
        "outside": lambda x: edits.mark_outside(x, a, (f, g)),
        "attr": lambda x: edits.set_attribute(x, "k", str(f), target_id=a),
        "add": lambda x: edits.add_target(x),
    }
    return kind, fns[kind]


@st.composite
def edit_lists(draw):
    return [_edit(draw) for _ in range(draw(st.integers(1, 8)))]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edit_lists())
def test_edit_sequences_undo_and_redo_exactly(small, steps):
    states, diffs = [small], []
    for _name, fn in steps:
        try:
            new = fn(states[-1])
        except AnnotationError:
            continue  # an impossible edit is refused and changes nothing
        d = json.loads(json.dumps(diff(states[-1], new)))  # through the journal's JSON
        diffs.append(d)
        states.append(new)
    cur = states[-1]
    for d, prev in zip(reversed(diffs), reversed(states[:-1])):
        cur = apply_diff(cur, invert_diff(d))
        assert cur == prev
    for d, nxt in zip(diffs, states[1:]):
        cur = apply_diff(cur, d)
        assert cur == nxt


words = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True)
LINES = st.one_of(
    st.builds(lambda a, b, f: f"swap {a} {b} {f}", ids, ids, frames),
    st.builds(lambda a, f, w: f"set-part {a} {f} {w} 1.5 -2", ids, frames, words),
    st.builds(lambda a, f, x, y: f"set-region {a} {f} box {x} {y} 3 4", ids, frames,
              st.floats(-50, 50, allow_nan=False), st.floats(-50, 50, allow_nan=False)),
    st.builds(lambda a, w: f"relabel {a} '{w} {w}'", ids, words),
    st.builds(lambda a, f: f"occlude {a} {f}-{f + 2} --region '0,0 1,0 1,1' --hidden", ids, frames),
    st.builds(lambda k, f: f"event add {k} {f} --targets 1,2 --attr who={k}",
              st.sampled_from(["grouping", "exiting", "observed"]), frames),
)


@settings(max_examples=100, deadline=None)
@given(LINES)
def test_canonical_text_round_trip(line):
    cmd = parse_line(line)
    again = parse_line(cmd.text())
    assert again.spec is cmd.spec and again.values == cmd.values and again.text() == cmd.text()
    assert cmd.spec.name in COMMANDS
