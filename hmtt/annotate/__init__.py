"""Ground-truth annotation without a display (issue 6; the thesis's tool of §6.3).

* :mod:`~hmtt.annotate.edits` — pure edit functions ``Annotation -> Annotation``;
* :mod:`~hmtt.annotate.script` — the edit-command language (one command per line);
* :mod:`~hmtt.annotate.interpolate` — keyframe interpolation;
* :mod:`~hmtt.annotate.propagate` — tracker-assisted propagation (mean-shift by default);
* :mod:`~hmtt.annotate.review` — likely mistakes;
* :mod:`~hmtt.annotate.masks` — visible / full mask PNGs (Fig. 6.22);
* :mod:`~hmtt.annotate.store`, :mod:`~hmtt.annotate.journal`, :mod:`~hmtt.annotate.codec`
  — an annotation file edited safely: lock, atomic saves, journal, undo/redo.

The command line is ``hmtt-annotate`` (:mod:`hmtt.cli.annotate_edit`); the user guide is
``annotate/README.md``.
"""
