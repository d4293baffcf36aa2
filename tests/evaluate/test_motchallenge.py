"""MOTChallenge ground-truth preprocessing (hmtt.evaluate.motchallenge) against
TrackEval 1.3.0's MotChallenge2DBox run end to end on the same files."""

from __future__ import annotations

import contextlib
import io

import numpy as np
import pytest

from hmtt.datasets.formats import mot
from hmtt.errors import EvaluationError
from hmtt.evaluate import EvalConfig, score


def _write(path, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(",".join(f"{v:g}" for v in r) + "\n" for r in rows))


def _hand_case():
    gt, pred = [], []
    for f in range(1, 7):
        gt.append((f, 1, 10, 10, 40, 100, 1, 1, 1.0))  # pedestrian
        gt.append((f, 2, 200, 10, 40, 100, 0, 1, 1.0))  # pedestrian flagged 0
        gt.append((f, 3, 400, 10, 40, 100, 1, 7, 1.0))  # static person: a distractor
        gt.append((f, 4, 500, 300, 80, 60, 0, 3, 1.0))  # car, flagged 0
        pred.append((f, 11, 12, 10, 40, 100, 0.9, -1, -1, -1))  # on person 1
        pred.append((f, 12, 201, 10, 40, 100, 0.8, -1, -1, -1))  # on the ignored person 2
        pred.append((f, 13, 401, 10, 40, 100, 0.7, -1, -1, -1))  # on distractor 3: removed
        pred.append((f, 14, 500, 300, 80, 60, 0.2, -1, -1, -1))  # on the car (not a distractor)
    return gt, pred


def test_hand_computed_mot17_case(tmp_path):
    gt, pred = _hand_case()
    _write(tmp_path / "gt.txt", gt)
    _write(tmp_path / "pred.txt", pred)
    s = score(mot.read(tmp_path / "gt.txt"), mot.read(tmp_path / "pred.txt"))
    # scored: person 1 (6 boxes) against results 11, 12, 14 (18 boxes); 13 is dropped on
    # the distractor, 2 and 4 are flagged 0, 3 is not a pedestrian
    assert (s.clear.n_gt, s.clear.n_pred, s.clear.TP, s.clear.FP, s.clear.FN) == (6, 18, 6, 12, 0)
    assert s.clear.MOTA == pytest.approx(1 - 12 / 6)
    assert s.preprocessing == {"gt_removed_flag_0": 12, "gt_removed_not_pedestrian": 6,
                               "results_removed_on_distractors": 6}
    off = score(mot.read(tmp_path / "gt.txt"), mot.read(tmp_path / "pred.txt"),
                EvalConfig(mot_preprocessing="off"))
    # off (TrackEval's DO_PREPROC = False): only the flag-0 rows go; 3 is scored, 13 kept
    assert (off.clear.n_gt, off.clear.n_pred, off.clear.TP, off.clear.FP) == (12, 24, 12, 12)


def test_mot15_ground_truth_is_untouched(tmp_path):
    # 2D MOT15 layout: no class column, flag -1; nothing is removed
    _write(tmp_path / "gt.txt", [(1, 1, 0, 0, 10, 10, -1), (2, 1, 1, 0, 10, 10, -1)])
    _write(tmp_path / "pred.txt", [(1, 5, 0, 0, 10, 10, 1, -1, -1, -1)])
    s = score(mot.read(tmp_path / "gt.txt"), mot.read(tmp_path / "pred.txt"))
    assert (s.clear.n_gt, s.clear.TP, s.clear.FN) == (2, 1, 1)
    assert s.preprocessing == {"gt_removed_flag_0": 0, "gt_removed_not_pedestrian": 0,
                               "results_removed_on_distractors": 0}


def test_unknown_class_is_refused_where_trackeval_refuses_it(tmp_path):
    _write(tmp_path / "gt.txt", [(1, 1, 0, 0, 10, 10, 1, 14, 1.0), (2, 1, 0, 0, 10, 10, 1, 1, 1)])
    _write(tmp_path / "pred.txt", [(1, 5, 0, 0, 10, 10, 1, -1, -1, -1)])
    gt, pred = mot.read(tmp_path / "gt.txt"), mot.read(tmp_path / "pred.txt")
    with pytest.raises(EvaluationError, match="class 14"):
        score(gt, pred)
    # TrackEval checks only frames with results, and not without preprocessing
    assert score(gt, pred, EvalConfig(mot_preprocessing="off")).clear.TP == 1
    _write(tmp_path / "late.txt", [(2, 5, 0, 0, 10, 10, 1, -1, -1, -1)])
    s = score(gt, mot.read(tmp_path / "late.txt"))  # class 14 is in frame 1: dropped there
    assert (s.clear.n_gt, s.clear.TP) == (1, 1)


def test_low_level_tracks_do_not_take_a_distractors_match():
    # the result's LLT records (level = llt) are never scored: they must not win the
    # distractor match from the scored track 11, as TrackEval, fed tracks.txt, never sees them
    from hmtt.annotations import Annotation, Kind, SequenceInfo, Target, TargetRecord, attrs
    from hmtt.geometry import Box

    gt = mot.parse_text("1,1,0,0,100,100,1,1,1\n1,2,10,0,100,100,1,8,1\n")
    recs = (TargetRecord(frame=1, target_id=11, kind=Kind.SINGLE, box=Box(2, 0, 100, 100)),
            TargetRecord(frame=1, target_id=50, kind=Kind.SINGLE, box=Box(0, 0, 100, 100)))
    pred = Annotation(sequence=SequenceInfo(name="", first_frame=1), records=recs, targets=(
        Target(11, Kind.SINGLE), Target(50, Kind.SINGLE, attributes=attrs({"level": "llt"}))))
    s = score(gt, pred)
    assert (s.clear.TP, s.clear.FN, s.preprocessing["results_removed_on_distractors"]) == (1, 0, 0)


def test_flag_and_class_read_as_trackeval_casts_them():
    # mixed column counts (no mot.columns): still MOTChallenge; a 0.5 flag is int 0 (dropped);
    # column 8 of an 8-column row is the class
    gt = mot.parse_text("1,1,10,10,40,100,1\n1,2,200,10,40,100,0.5,1,1\n"
                        "1,3,400,10,40,100,1,8\n")
    pred = mot.parse_text("1,7,10,10,40,100,1,-1,-1,-1\n1,8,200,10,40,100,1,-1,-1,-1\n"
                          "1,9,400,10,40,100,1,-1,-1,-1\n")
    s = score(gt, pred)
    # 1 scored; 2 flag 0.5 -> 0 dropped (its result 8 is a FP); 3 a distractor: 9 removed
    assert (s.clear.n_gt, s.clear.n_pred, s.clear.TP, s.clear.FP) == (1, 2, 1, 1)
    assert s.preprocessing == {"gt_removed_flag_0": 1, "gt_removed_not_pedestrian": 1,
                               "results_removed_on_distractors": 1}


def _trackeval_mot(root, seq, n_frames, benchmark):
    te = pytest.importorskip("trackeval")
    cfg = te.Evaluator.get_default_eval_config()
    cfg.update(PRINT_RESULTS=False, PRINT_CONFIG=False, OUTPUT_SUMMARY=False,
               OUTPUT_DETAILED=False, PLOT_CURVES=False, USE_PARALLEL=False,
               TIME_PROGRESS=False, DISPLAY_LESS_PROGRESS=True)
    d = te.datasets.MotChallenge2DBox.get_default_dataset_config()
    d.update(GT_FOLDER=str(root / "gt"), TRACKERS_FOLDER=str(root / "trackers"),
             BENCHMARK=benchmark, SPLIT_TO_EVAL="train", TRACKERS_TO_EVAL=["t"],
             PRINT_CONFIG=False)
    with contextlib.redirect_stdout(io.StringIO()):
        res, _ = te.Evaluator(cfg).evaluate(
            [te.datasets.MotChallenge2DBox(d)],
            [te.metrics.HOTA(), te.metrics.CLEAR({"PRINT_CONFIG": False}),
             te.metrics.Identity({"PRINT_CONFIG": False})])
    return res["MotChallenge2DBox"]["t"][seq]["pedestrian"]


@pytest.mark.parametrize("seed,benchmark", [(0, "MOT17"), (1, "MOT17"), (2, "MOT20"), (3, "MOT17")])
def test_random_mot17_files_score_as_trackeval(tmp_path, seed, benchmark):
    pytest.importorskip("trackeval")
    rng = np.random.default_rng(seed)
    n_frames, n_targets = 40, 9
    seq = f"{benchmark}-99"
    gtd = tmp_path / "gt" / f"{benchmark}-train" / seq
    (gtd / "gt").mkdir(parents=True)
    (gtd / "seqinfo.ini").write_text(
        f"[Sequence]\nname={seq}\nimDir=img1\nframeRate=30\nseqLength={n_frames}\n"
        "imWidth=640\nimHeight=480\nimExt=.jpg\n")
    (tmp_path / "gt" / "seqmaps").mkdir()
    (tmp_path / "gt" / "seqmaps" / f"{benchmark}-train.txt").write_text(f"name\n{seq}\n")
    classes = rng.choice([1, 1, 1, 1, 2, 3, 6, 7, 8, 12, 13], n_targets)
    flags = (rng.random(n_targets) > 0.2).astype(int)
    start = rng.uniform(20, 560, (n_targets, 2))
    vel = rng.uniform(-3, 3, (n_targets, 2))
    size = rng.uniform(20, 60, (n_targets, 2))
    gt, pred = [], []
    for f in range(1, n_frames + 1):
        for k in range(n_targets):
            if rng.random() < 0.1:
                continue
            x, y = start[k] + vel[k] * f
            gt.append((f, k + 1, round(x, 1), round(y, 1), round(size[k, 0], 1),
                       round(size[k, 1], 1), flags[k], classes[k], 1))
            if rng.random() < 0.85:
                j = rng.normal(0, 0.08 * size[k].mean(), 2)
                tid = 100 + k if f < n_frames // 2 or k % 3 else 200 + k  # some id changes
                pred.append((f, tid, round(x + j[0], 1), round(y + j[1], 1),
                             round(size[k, 0], 1), round(size[k, 1], 1), 1, -1, -1, -1))
        if rng.random() < 0.5:  # a stray result
            pred.append((f, 900 + f % 4, *np.round(rng.uniform(0, 600, 2), 1), 30, 30, 1, -1, -1, -1))
    _write(gtd / "gt" / "gt.txt", gt)
    _write(tmp_path / "trackers" / f"{benchmark}-train" / "t" / "data" / f"{seq}.txt", pred)
    te = _trackeval_mot(tmp_path, seq, n_frames, benchmark)
    s = score(mot.read(gtd / "gt" / "gt.txt"),
              mot.read(tmp_path / "trackers" / f"{benchmark}-train" / "t" / "data" / f"{seq}.txt"),
              EvalConfig(mot_preprocessing=benchmark.lower()))
    assert s.preprocessing["results_removed_on_distractors"] > 0
    assert (s.clear.TP, s.clear.FP, s.clear.FN) == (te["CLEAR"]["CLR_TP"], te["CLEAR"]["CLR_FP"],
                                                    te["CLEAR"]["CLR_FN"])
    assert (s.clear.IDTP, s.clear.IDFP, s.clear.IDFN) == (te["Identity"]["IDTP"],
                                                          te["Identity"]["IDFP"],
                                                          te["Identity"]["IDFN"])
    assert s.clear.IDF1 == pytest.approx(te["Identity"]["IDF1"], abs=1e-9)
    for name in ("HOTA", "DetA", "AssA", "LocA"):
        np.testing.assert_allclose(getattr(s.hota, name), te["HOTA"][name], atol=1e-9, rtol=0)
