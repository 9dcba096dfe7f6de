"""Early task evidence on JIGSAWS: what else was tried to identify the task within a third.

Nested leave-one-surgeon-out over the development surgeons (B-F, 44 trials), exactly as
``skilltransfer recognize loso``: each outer fold chooses its decision rule (clip, margin, and
here the variant's own setting) on inner folds of its four training surgeons, never on the
held-out one. The CHMM variants re-score the per-movement evidence of the default ``chmm``
recognizer (``frame="past_mean"``, position only); the per-primitive scores of every trial
under the 15 trainings (five 4-surgeon and ten 3-surgeon sets) are computed once and cached.

Variants (docs/guidance.md, "Online identification: ..."):

``baseline``
    The recognizer's rule: per task, the best primitive of the movement's arm plus the log of
    its share, the CHMM evidence alone (43 full, 29 identified, 26 within the first third,
    ceiling 32 of 44 since the resampling fix; 43 / 29 / 29 / 31 before).
``time_prior``
    The primitive's share replaced by P(primitive | time into the trial): a Gaussian kernel
    (bandwidth ``h`` seconds, chosen on the inner folds or fixed) over the start times of the
    training movements it explains. A task's later primitives then no longer explain a
    trial's first movements.
``chain``
    Each task and arm a Markov chain over its primitive types (initial and transition counts
    of the training trials' type sequences, add-``alpha`` smoothing); a movement's evidence is
    the chain's one-step predictive log-likelihood (the Forward recursion over types), i.e. the
    task as an *ordered* sequence of primitives (eqs. 6-7) rather than a bag of them.
``layout``
    The CHMM evidence plus ``w`` times the log-posterior of that discriminant (scikit-learn's
    LDA, equal priors, trained on the training surgeons' trials at the prefixes 4-30 s), at
    each movement's end: the proxy that led to the recognizer's layout evidence
    (``recognition/_layout.py``); features the mean ("mean") or the mean and spread
    ("mean+std") of the tool vector, ``w`` and the feature set fixed or chosen on the inner folds.
``frame``
    The ``layout`` evidence plus ``wf`` times the running mean, over the samples so far, of a
    per-sample classifier's log-posterior (scikit-learn's gradient-boosted trees, trained on
    every third sample of the training surgeons' trials): each sample described by what a live
    stream gives without the set-up's pose -- each tool's speed (from its positions, over five
    samples), its gripper angle, and the left-minus-right tool vector. Many more training
    samples than the trial-level discriminant has, and non-linear; ``w`` and ``wf`` chosen on
    the inner folds.
``lda``
    Not a CHMM: linear discriminant analysis (equal priors) of the mean left-minus-right tool
    vector over the first ``T`` seconds, trained on the training surgeons' trials at the same
    ``T`` -- a trial-level discriminative baseline of what the inter-instrument layout alone
    tells at a fixed time.

Prints, per variant, full trials correct, right task identified, right within the first
third and the ceiling (right task leading at a third of the trial), of 44.

    .venv/bin/python tools/jigsaws_online_evidence.py JIGSAWS_DIR [--cache scores.json]

About 11 min of CPU for the cache on a 2-core Xeon-class machine (8 min of wall time with
``--workers 2``), then seconds per variant; the ``frame`` rows fit 15 tree ensembles first
(about 4 min).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import pathlib

import numpy as np
from scipy.special import logsumexp

from skilltransfer.pipelines.recognition_loso import LAYOUT_GRID, _load, _train, decide, leader_at, select_decision
from skilltransfer.recognition import movement_segments
from skilltransfer.recognition._resample import resample_to_count


def training_sets(surgeons: list[str]) -> list[tuple[str, ...]]:
    outer = [tuple(x for x in surgeons if x != h) for h in surgeons]
    inner = [tuple(x for x in surgeons if x not in pair) for pair in itertools.combinations(surgeons, 2)]
    return outer + inner


def _score_training_set(demos: dict, tr: tuple[str, ...]) -> dict:
    rec = _train(demos, list(tr), {})
    lib = rec.library_
    frame = next(iter(lib)).frame
    res = {}
    for (task, s, name), d in demos.items():
        arms = [a for a in d.arm_names if any(a in t.arms for t in lib)]
        t0 = float(d[arms[0]].time[0])
        mv = []
        for m in movement_segments(d, rec._segmenter(), arms, frame=frame):
            sc, resampled = {}, {}
            for t in lib:
                if t.n_points not in resampled:  # the same points for every task
                    resampled[t.n_points] = resample_to_count(m.points, t.n_points)
                q = resampled[t.n_points]
                sc[t.name] = [(i, p.position_chmm.loglik(q) / len(q), p.weight)
                              for i, p in enumerate(t.primitives) if p.arm == m.arm]
            mv.append((m.arm, float(m.t_start) - t0, float(m.t_end) - t0, sc))
        res[name] = {"task": task, "surgeon": s, "duration": float(d.duration), "movements": mv}
    return res


def cache_scores(demos: dict, workers: int = 1) -> dict:
    """{training set: {trial: {task, surgeon, duration, movements: [(arm, t_start, t_end,
    {task: [(primitive, loglik per point, weight), ...]})]}}}; ``workers`` processes."""
    from concurrent.futures import ProcessPoolExecutor

    surgeons = sorted({s for _, s, _ in demos})
    sets = training_sets(surgeons)
    out = {}
    with ProcessPoolExecutor(max_workers=max(1, workers)) as pool:
        futures = {pool.submit(_score_training_set, demos, tr): tr for tr in sets}
        for fut, tr in futures.items():
            out["".join(tr)] = fut.result()
            print(f"  scored under training set {''.join(tr)}", flush=True)
    return out


def _best_type(cand) -> int:
    return max(cand, key=lambda c: c[1] + math.log(max(c[2], 1e-12)))[0]


def _assignments(res: dict, train: list[str]):
    """(task, arm) -> per training trial, the list of (primitive type, start time) of its movements."""
    seqs: dict = {}
    for r in res.values():
        if r["surgeon"] not in train:
            continue
        per: dict = {}
        for arm, ts, _, sc in r["movements"]:
            if sc[r["task"]]:
                per.setdefault(arm, []).append((_best_type(sc[r["task"]]), ts))
        for arm, s in per.items():
            seqs.setdefault((r["task"], arm), []).append(s)
    return seqs


def evidence_baseline(res, name, train, setting):
    ev = []
    for _, _, te, sc in res[name]["movements"]:
        ev.append((te, {x: (max(ll + math.log(max(w, 1e-12)) for _, ll, w in c) if c else -1e3)
                        for x, c in sc.items()}))
    return ev


def evidence_time_prior(res, name, train, h):
    times: dict = {}
    for key, trials in _assignments(res, train).items():
        for s in trials:
            for k, ts in s:
                times.setdefault(key, {}).setdefault(k, []).append(ts)
    ev = []
    for arm, ts, te, sc in res[name]["movements"]:
        e = {}
        for x, cand in sc.items():
            if not cand:
                e[x] = -1e3
                continue
            dens = {}
            for k, _, _ in cand:
                t = np.asarray(times.get((x, arm), {}).get(k, []))
                dens[k] = (np.exp(-0.5 * ((ts - t) / h) ** 2).sum() / h if t.size else 0.0) + 1e-6
            z = sum(dens.values())
            e[x] = max(ll + math.log(dens[k] / z) for k, ll, _ in cand)
        ev.append((te, e))
    return ev


def evidence_chain(res, name, train, alpha):
    chains = {}
    for key, trials in _assignments(res, train).items():
        ks = sorted({k for s in trials for k, _ in s})
        ix = {k: i for i, k in enumerate(ks)}
        pi, A = np.full(len(ks), alpha), np.full((len(ks), len(ks)), alpha)
        for s in trials:
            pi[ix[s[0][0]]] += 1
            for (a, _), (b, _) in zip(s[:-1], s[1:]):
                A[ix[a], ix[b]] += 1
        chains[key] = (ks, np.log(pi / pi.sum()), np.log(A / A.sum(1, keepdims=True)))
    state: dict = {}
    ev = []
    for arm, _, te, sc in res[name]["movements"]:
        e = {}
        for x, cand in sc.items():
            if not cand or (x, arm) not in chains:
                e[x] = -1e3
                continue
            ks, lpi, lA = chains[(x, arm)]
            ll = {k: v for k, v, _ in cand}
            b = np.array([ll.get(k, -1e3) for k in ks])
            prev = state.get((x, arm))
            joint = (lpi if prev is None else logsumexp(prev[:, None] + lA, axis=0)) + b
            inc = float(logsumexp(joint))
            state[(x, arm)] = joint - inc
            e[x] = inc
        ev.append((te, e))
    return ev


def nested(cache: dict, evidence, settings) -> dict:
    surgeons = sorted({r["surgeon"] for r in next(iter(cache.values())).values()})

    def key(excl):
        return "".join(x for x in surgeons if x not in excl)

    tot = {"full": 0, "identified": 0, "first_third": 0, "ceiling": 0}
    chosen = []
    for held in surgeons:
        train = [x for x in surgeons if x != held]
        best = None
        for setting in settings:
            inner = []
            for s_in in train:
                res = cache[key((held, s_in))]
                tr_in = [x for x in train if x != s_in]
                inner += [(r["task"], r["duration"], evidence(res, n, tr_in, setting))
                          for n, r in res.items() if r["surgeon"] == s_in]
            sel = select_decision(inner)
            score = (sel["inner_online_first_third"], sel["inner_full_correct"])
            if best is None or score > best[0]:
                best = (score, setting, sel)
        _, setting, sel = best
        chosen.append({"held_out": held, "setting": setting, "clip": sel["clip"], "margin": sel["margin"]})
        res = cache[key((held,))]
        for n, r in res.items():
            if r["surgeon"] != held:
                continue
            ev = evidence(res, n, train, setting)
            full, ident, t = decide(ev, sel["clip"], sel["margin"])
            tot["full"] += full == r["task"]
            tot["identified"] += ident == r["task"]
            tot["first_third"] += ident == r["task"] and t is not None and t <= r["duration"] / 3
            tot["ceiling"] += leader_at(ev, sel["clip"], r["duration"] / 3) == r["task"]
    return {**tot, "chosen": chosen}


def _tool_vector_feature(d, t_s: float, kind: str) -> np.ndarray:
    left, right = d["left"], d["right"]
    m = (left.time - left.time[0]) <= max(t_s, 0.5)
    rel = left.position[m] - right.position[m]
    return rel.mean(axis=0) if kind == "mean" else np.concatenate([rel.mean(axis=0), rel.std(axis=0)])


class LayoutProxy:
    """Evidence of the ``layout`` variant (LDAs and features cached per training set)."""

    def __init__(self, demos: dict) -> None:
        self.demos = demos
        self.by_name = {n: d for (_, _, n), d in demos.items()}
        self.tasks = sorted({t for t, _, _ in demos})
        self._lda: dict = {}
        self._feat: dict = {}

    def _posterior(self, kind: str, name: str, t: float, train) -> dict[str, float]:
        from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

        key = (kind, tuple(train))
        if key not in self._lda:
            X, y = [], []
            for (task, s, _), d in self.demos.items():
                if s in train:
                    for ts in (4.0, 8.0, 12.0, 16.0, 20.0, 30.0):
                        X.append(_tool_vector_feature(d, ts, kind))
                        y.append(task)
            self._lda[key] = LinearDiscriminantAnalysis(priors=[1 / len(self.tasks)] * len(self.tasks)).fit(X, y)
        fk = (kind, name, round(t, 2))
        if fk not in self._feat:
            self._feat[fk] = _tool_vector_feature(self.by_name[name], t, kind)
        c = self._lda[key]
        return dict(zip(c.classes_, c.predict_log_proba([self._feat[fk]])[0]))

    def evidence(self, res, name, train, setting):
        kind, w = setting
        out, prev = [], dict.fromkeys(self.tasks, 0.0)
        for te, e in evidence_baseline(res, name, train, None):
            lp = self._posterior(kind, name, te, train)
            out.append((te, {x: e[x] + w * (lp[x] - prev[x]) for x in e}))
            prev = lp
        return out


def _sample_features(d) -> np.ndarray:
    """Per sample: each tool's speed (positions five samples apart), its gripper angle, and the
    left-minus-right tool vector (7 columns; what a live stream gives, invariant to a set-up
    translation)."""
    cols = []
    for arm in ("left", "right"):
        rec = d[arm]
        p, t = np.asarray(rec.position, float), np.asarray(rec.time, float)
        k = min(5, len(p) - 1)
        v = np.zeros(len(p))
        if k > 0:
            v[k:] = np.linalg.norm(p[k:] - p[:-k], axis=1) / (t[k:] - t[:-k])
            v[:k] = v[k] if len(p) > k else 0.0
        g = np.asarray(rec.gripper_angle, float)
        cols += [v, g if rec.gripper_time is None else np.interp(t, rec.gripper_time, g)]
    rel = np.asarray(d["left"].position, float) - np.asarray(d["right"].position, float)
    return np.column_stack(cols + [rel])


class FrameProxy:
    """Evidence of the ``frame`` variant: per training set, gradient-boosted trees over the
    per-sample features; per trial, the running mean of their log-posteriors (cached)."""

    def __init__(self, demos: dict, layout: LayoutProxy) -> None:
        self.demos, self.layout = demos, layout
        self.tasks = sorted({t for t, _, _ in demos})
        self._feat = {n: _sample_features(d) for (_, _, n), d in demos.items()}
        self._mean: dict = {}

    def _running_mean(self, name: str, train) -> np.ndarray:
        key = (tuple(train), name)
        if key not in self._mean:
            from sklearn.ensemble import HistGradientBoostingClassifier

            X = np.vstack([self._feat[n][::3] for (_, s, n) in self.demos if s in train])
            y = np.concatenate([[t] * len(self._feat[n][::3]) for (t, s, n) in self.demos if s in train])
            clf = HistGradientBoostingClassifier(max_iter=100, learning_rate=0.1, max_leaf_nodes=15,
                                                 early_stopping=False, random_state=0).fit(X, y)
            assert list(clf.classes_) == self.tasks
            for (_, s, n) in self.demos:
                if s not in train:
                    lp = np.log(np.clip(clf.predict_proba(self._feat[n]), 1e-6, 1.0))
                    self._mean[(tuple(train), n)] = np.cumsum(lp, axis=0) / np.arange(1, len(lp) + 1)[:, None]
        return self._mean[key]

    def evidence(self, res, name, train, setting):
        w, wf = setting
        d = self.layout.by_name[name]
        t = np.asarray(d["left"].time, float) - float(d["left"].time[0])
        fm = self._running_mean(name, train)
        out, prev = [], dict.fromkeys(self.tasks, 0.0)
        for te, e in evidence_baseline(res, name, train, None):
            lp = self.layout._posterior("mean+std", name, te, train)
            i = max(int(np.searchsorted(t, te, side="right")) - 1, 0)
            cur = {x: w * lp[x] + wf * fm[i][j] for j, x in enumerate(self.tasks)}
            out.append((te, e, {x: cur[x] - prev[x] for x in self.tasks}))  # unclipped, as the recognizer's layout
            prev = cur
        return out


def lda_at(demos: dict, t_s: float) -> int:
    """Trials of held-out surgeons classified right by LDA on the mean tool vector over [0, t_s]."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis

    def feat(d):
        left, right = d["left"], d["right"]
        m = (left.time - left.time[0]) <= t_s
        return (left.position[m] - right.position[m]).mean(axis=0)

    items = list(demos.items())
    ok = 0
    for held in sorted({s for _, s, _ in demos}):
        tr = [(k, d) for k, d in items if k[1] != held]
        tasks = sorted({k[0] for k, _ in tr})
        clf = LinearDiscriminantAnalysis(priors=[1 / len(tasks)] * len(tasks))
        clf.fit(np.array([feat(d) for _, d in tr]), [k[0] for k, _ in tr])
        ok += sum(clf.predict([feat(d)])[0] == k[0] for k, d in items if k[1] == held)
    return int(ok)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", type=pathlib.Path, help="unpacked JIGSAWS folder (Knot_Tying/, ...)")
    ap.add_argument("--cache", type=pathlib.Path, default=pathlib.Path("jigsaws_scores.json"))
    ap.add_argument("--workers", type=int, default=1, help="processes for the 15 trainings")
    args = ap.parse_args()
    demos = _load(str(args.data))
    if args.cache.is_file():
        cache = json.loads(args.cache.read_text())
    else:
        print("scoring every trial under the 15 trainings (about 11 min of CPU)", flush=True)
        cache = cache_scores(demos, args.workers)
        args.cache.write_text(json.dumps(cache))
    rows = [("baseline", evidence_baseline, [None])]
    rows += [(f"time_prior h={h:g} s", evidence_time_prior, [h]) for h in (3.0, 5.0, 10.0, 20.0)]
    rows += [("time_prior h chosen on inner folds", evidence_time_prior, [3.0, 5.0, 10.0, 20.0])]
    rows += [(f"chain alpha={a:g}", evidence_chain, [a]) for a in (0.1, 1.0)]
    lay = LayoutProxy(demos)
    rows += [(f"layout {k} w={w:g}", lay.evidence, [(k, w)]) for k in ("mean", "mean+std") for w in (0.5, 1, 2, 5)]
    rows += [("layout, set and w chosen on inner folds", lay.evidence,
              [(k, w) for k in ("mean", "mean+std") for w in (0.5, 1, 2, 5)])]
    frm = FrameProxy(demos, lay)
    rows += [(f"frame wf={wf:g}, layout w chosen", frm.evidence, [(w, wf) for w in LAYOUT_GRID])
             for wf in (1.0, 2.0, 5.0)]
    rows += [("frame, wf and w chosen on inner folds", frm.evidence,
              [(w, wf) for w in LAYOUT_GRID for wf in (0.0, 0.5, 1, 2, 5, 10)])]
    print(f"{'variant':38s} full  identified  first third  ceiling at 1/3   (of 44)")
    for label, fn, settings in rows:
        r = nested(cache, fn, settings)
        print(f"{label:38s} {r['full']:4d}  {r['identified']:10d}  {r['first_third']:11d}  {r['ceiling']:14d}",
              flush=True)
    for t_s in (4.0, 6.0, 8.0, 10.0, 12.0):
        print(f"lda on the mean tool vector over the first {t_s:g} s: {lda_at(demos, t_s)} of 44 right")


if __name__ == "__main__":
    main()
