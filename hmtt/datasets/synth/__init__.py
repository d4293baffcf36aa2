"""Synthetic scenes with exact ground truth: the embedded default and the oracle of the tests.

``generate(scenario, seed=..., size=..., n_frames=...)`` returns a :class:`SynthScene`, a
:class:`~hmtt.datasets.sequence.Sequence` whose frames render lazily and deterministically
per index (sensor noise from ``np.random.default_rng([seed, index])``), with
``ground_truth()`` exact, ``masks(index)`` (visible and full masks per target),
``class_truth(index)`` (background / person / shadow / highlight / overlay per pixel),
``background(index)`` (the clean background, illumination included) and ``roi``.
``write_scene(scene, out_dir)`` writes ``frames/`` (PNG) and ``gt.xml`` (hmtt XML).

Scenarios (:data:`SCENARIOS`): ``pf-crossing`` (thesis §6.2), ``groups`` and ``conditions``.
The event definitions are in :mod:`hmtt.datasets.synth.events`; docs/synthetic.md has
the whole description.
"""

from hmtt.datasets.synth.events import EventConfig, derive_events
from hmtt.datasets.synth.render import BACKGROUND, HIGHLIGHT, OVERLAY, PERSON, SHADOW
from hmtt.datasets.synth.scenarios import SCENARIOS
from hmtt.datasets.synth.scene import SynthScene, generate, write_scene

__all__ = ["SCENARIOS", "generate", "SynthScene", "write_scene", "EventConfig",
           "derive_events", "BACKGROUND", "PERSON", "SHADOW", "HIGHLIGHT", "OVERLAY"]
