"""The chapter-4 SOCP tracker on shipped clips of ``geta/MocapTrack-v0`` (issue 5).

For each clip, tracked from its first frame to its end or a fall (``geta.baselines.track_clip``, all in
Rust), on the kinematic retarget or the balanced reference (``balance_reference``), with or without step
1's preload (``min_link_load``) and the fall guard of §4.6.4 (blending toward the clip's first frame): how
far it got, the RMS joint-angle and root errors, and per foot the RMS difference between the optimized
contact wrench (step 1's w*) and the simulated one (rapier's floor contact impulses), as a fraction of
body weight. The closed loop is chaotic (the float32 rounding of the observation alone moves a fall by
seconds), so each setting also runs at five floor frictions, 0.8-1.2, and the table gives their median
reached time and how many reached the clip's end. Writes ``evals/reports/tracking.md`` and
``evals/reports/tracking_wrench.png`` (the left foot's six wrench components over time, optimized red and
simulated blue, like the dissertation's Fig. 4.8). Plots are drawn with Pillow (a dependency of imageio,
in the test extra).

    python evals/eval_tracking.py [--solver algorithm1|clarabel] [--clips cmu_02_05 ...]
"""

from __future__ import annotations

import argparse
import pathlib
import time

import numpy as np
from PIL import Image, ImageDraw

import geta

# In place: the two "I'm a little teapot" clips of the dissertation's §4.6.2 and DeepMimic's punch;
# stepping: a walk (§4.6.3 tracks side and forward steps).
CLIPS = ["cmu_02_05", "cmu_05_12", "deepmimic_punch", "cmu_07_02", "deepmimic_walk"]
COMPONENTS = ["f_x", "f_y", "f_z", "m_x", "m_y", "m_z"]
REPORTS = pathlib.Path(__file__).parent / "reports"
# (reference, step 1, fall guard, moment weight, PD gains kp / kd). Step 1 is the print's (no preload, the
# reference's contacts trusted) or ours (the defaults: a 5% preload per contact link, contacts gated at
# 5 mm). The dissertation's tracker on the kinematic retarget, alone and in the previous report's best
# survival setting; then the default tracker (balanced reference) alone, with softer gains, with the guard,
# and with a lighter moment.
DEFAULT_GAINS = (56.0, 18.0)
SETTINGS = [
    ("kinematic", "print", False, 1.0, DEFAULT_GAINS),
    ("kinematic", "print", True, 0.2, DEFAULT_GAINS),
    ("balanced", "ours", False, 1.0, DEFAULT_GAINS),
    ("balanced", "ours", False, 1.0, (49.0, 20.0)),
    ("balanced", "ours", True, 1.0, DEFAULT_GAINS),
    ("balanced", "ours", True, 0.2, DEFAULT_GAINS),
]
STEP1 = {
    "print": {"min_link_load": 0.0, "contact_gate": float("inf")},
    "ours": {"min_link_load": 0.05, "contact_gate": 0.005},
}
FRICTIONS = [0.8, 0.9, 1.0, 1.1, 1.2]


# Diagnosis of the rerun after issue 5's retargeting fixes, from
# `cargo run --release -p baselines --example track_diag -- CLIP 25` (per step: pose errors, reference and
# simulated contacts, optimized vs simulated normal force per foot, step 1's residual, all / m g).
NOTES = [
    "Reference fixes (`env-core/src/mocap/retarget.rs`): cubic Savitzky-Golay derivatives over 0.2 s "
    "(max |a_ref| 874 -> 639 rad/s² on cmu_05_12, 404 -> 86 on cmu_02_05); the Euler branch nearest the "
    "previous frame (the punch's raised arm had jumped to the shoulder-pitch limit, -3.0 rad); no sole "
    "below the floor (a swing foot had reached 7 cm into it); contact states from the robot's own soles; a "
    "planted foot the robot's leg left up to 5 cm above the floor lowered by that leg (the punch started on "
    "one foot, the other 1.7 cm up). The pelvis root-velocity fix (branch `pelvis`) made the optimized and "
    "simulated normal forces agree in double support (cmu_02_05 at 0.2 s: 0.459 vs 0.460 m g).",
    "cmu_02_05 (both feet flat throughout the reference): step 1 unloads one foot in the weight shifts "
    "(the left foot carries 0 at 0.6-1.0 s and lifts by a few mm); at 1.3-1.5 s the desired wrench's centre "
    "of pressure leaves the support (residual 0.15-0.6 m g) and the robot rolls over the left sole's edge "
    "(root angle error 0.03 -> 0.67 rad). The fall guard, blending toward the first frame, holds it longer.",
    "cmu_05_12 (before the levelling of lone edges, below): from 0.35 s the reference stood on the left "
    "heel edge alone (toes 12 cm up, right foot in "
    "the air) for 0.8 s; step 1's residual rises from 0.02 to 1.9 m g and the root angle error to 0.59 rad. "
    "That heel edge is the contact that fails first: optimized 0.5-0.9 m g against simulated 0.6-1.3 m g "
    "(the simulated foot lies flat). Near-straight knees switch the thigh twist between the knee plane "
    "and the foot's heading within a frame (r_hip_yaw steps of 0.6 rad), the remaining |a_ref| peaks.",
    "Step 1's moment weight (`TrackerConfig::moment_weight`; the kinematic retarget and the print's step 1, "
    "before this report's changes): with the guard, cmu_02_05 stands to its end "
    "for weights 0.1, 0.2 and 0.3, falls at ~5 s for 0.4-0.5, 13.2 s for 0.7 and 7.5 s for 1; the robot "
    "then spends ~80% of the steps with the guard's weight above 0.5, i.e. mostly holding the first frame "
    "(joint RMS ~0.3 rad), so this is survival rather than tracking. No other clip gains.",
    "deepmimic_punch: double support tracked (forces agree to 0.001 m g) until 0.25 s; then the left foot "
    "pivots on its ball (its toe corners move faster than 1 m/s, so the reference drops that contact) "
    "while the right foot steps, and from 0.35 s the only support is the left toe edge (residual "
    "0.7-1.2 m g): a stepping motion, not an in-place one.",
    "The kinematic retargets are not dynamically feasible for this robot: the centre of pressure their "
    "centroidal momentum rate demands (`Reference.demands()`, or `cargo run --release -p baselines --example "
    "track_diag -- CLIP cop [--raw]`) lies outside their own support in 301 of cmu_02_05's 927 frames (up to "
    "0.54 m), 260 of cmu_05_12's 677, 44 of deepmimic_punch's 65, 110 of cmu_07_02's 164 and 16 of "
    "deepmimic_walk's 39 (with the lone edges levelled, below). The balance filter "
    "(`env_core::mocap::balance`, the env's default `balance_reference=True`) moves the pelvis by the "
    "cart-table model's answer (at most 10 cm, feet held by their legs): cmu_02_05 then has 10 frames "
    "outside, by at most 1.9 cm, and its planted feet move by at most 2.3 mm; cmu_05_12 has 122, the "
    "punch 47, cmu_07_02 70 and the walk 5. What is left is support the filter cannot move the COM over "
    "in time: a single edge or point, or none (the punch's and 07_02's feet leave the floor).",
    "Step 1's preload (`TrackerConfig::min_link_load`, 5% of the weight on each contact link, spread over "
    "its vertices): without it step 1 unloads a planted foot whenever the desired COP lies under the other "
    "(cmu_02_05 at 0.86-0.92 s: the left foot at 0.000 m g, lifted in the simulation). Over 11 floor "
    "frictions 0.75-1.25 on cmu_02_05's balanced reference the unguarded tracker fell at a median 1.80 s "
    "without it and 4.25 s with it; guarded (m = 1), 1 and 9 of 11 runs reached the end. A preload only "
    "on the links step 1 left light, or only of their deficit, reached 3 of 11. The filter alone did not "
    "help (median 1.80 s unguarded against 1.65 s on the kinematic retarget); the preload alone neither "
    "(1.92 s): the two together do.",
    "Step 1's contact gate (`TrackerConfig::contact_gate`, 5 mm): a reference contact vertex carries force "
    "only where the robot's own sole corner is that low. On deepmimic_walk the tracker had loaded the "
    "landing left heel at 0.56 s while it was still in the air, and the robot fell off its right toes at "
    "0.6 s; gated, the walk reached its end at 2 of 5 frictions (0 trusting the reference, 1 at 1 and 2 cm), "
    "and the guarded cmu_02_05 at 5 of 5 (4 trusting it).",
    "A stance foot on an edge that is the only support is now levelled in retargeting, as face contacts "
    "were: cmu_05_12's left foot, alone on the floor, pitched 9° up (the mocap's toe base 2 cm above its "
    "ankle) for 0.7 s, so the robot was asked to balance on its heel edge and fell at 1.10 s at every "
    "friction. Levelled, its single support is tracked (step 1's residual ~0 to 0.86 s) and the robot "
    "falls at 1.50 s at every friction, in the weight transfer onto the right foot, which does not reach "
    "the floor in time (0.92-1.3 s: the gate keeps it unloaded, and the left sole is on its edge again).",
    "Floor contacts (`MocapTrack-v0`'s `substeps`, `contact_frequency`): under torque control the env now "
    "uses the cylinder env's stiff contacts (6 substeps, 150 Hz, damping ratio 10) instead of rapier's floor "
    "default (1 substep, 60 Hz), under which a foot carrying the robot sank 24 mm (cmu_05_12's single "
    "support; 3 mm now) and 2-11 mm in cmu_02_05's double support. With the defaults above, the unguarded "
    "tracker's median reached time went from 6.86 to 11.96 s on cmu_02_05 and from 1.50 to 7.97 s on "
    "cmu_05_12. deepmimic_walk lost: 2 of 5 frictions had reached its end (median 1.24 s), none does now "
    "(0.89 s). Single runs at one friction: 4 substeps at 150 Hz and at 120 Hz, 6 at 100, 150 and 200 Hz, "
    "8 at 150 Hz all beat the soft floor on both in-place clips; 6 / 150 Hz is the cylinder env's choice.",
    "The preload costs the support's edges: the §4.6.4 extreme pose, whose COP must reach the toe edge, "
    "falls with it and stands without (its test sets `min_link_load = 0`).",
    "PD gains (`TrackerConfig::kp`, `kd`, on every coordinate, the base's included): 56 / 18 (7.5 rad/s, "
    "damping ratio 1.2) instead of 100 / 20. Softer gains ask step 1 for less of the wrench the support "
    "cannot give when the robot strays (`track_diag CLIP 1000000 --wrench`: at 100 / 20 cmu_02_05 asked "
    "for 0.61 m g of lateral force at 12.6 s and got 0.30), stiffer ones follow the clip closer. Unguarded "
    "medians over the five frictions from `track_diag CLIP 1000000 --friction F --set kp=..,kd=..` "
    "(cmu_02_05, then cmu_05_12; before the gate fix below, 100 / 20: 12.8 and 8.0 s, 64 / 16: 14.9 and "
    "8.0 s), after it: 64 / 16 14.8 and 9.7 s, 56 / 18 15.3 (2 of 5 to the end) and 9.3 s, 49 / 20 the "
    "end at 5 of 5 and 4.8 s, 36 / 12 the end at 3 of 5 and 3.6 s, 64 / 20 15.2 and 7.1 s, 60 / 18 15.2 "
    "and 7.2 s. The outcome is chaotic in the gains, and the Python runs of this table differ from "
    "track_diag's in the last bits. Base and joints must move together: a base at 36 / 12 or 25 / 10 "
    "under joints at 64 / 16 fell at 3 s, a base at 100 / 20 held cmu_05_12 only 1.5 s.",
    "The contact gate now reads each vertex's real sole corner. It had read the vertex the 1 cm sole "
    "margin moves inward, which a sole pitched 40° onto its toes (cmu_05_12 from 3 s) holds 6.5 mm up, "
    "above the 5 mm gate: the toe the reference stood on never carried force and the robot balanced on "
    "one foot (test `a_sole_on_its_toe_edge_passes_the_gate_by_its_real_corner`). At 64 / 16: cmu_05_12 "
    "7.96 -> 9.66 s, cmu_07_02 0.29 -> 0.37 s, the punch 0.78 -> 0.84 s, the walk 0.98 -> 1.02 s, "
    "cmu_02_05 14.88 -> 14.84 s (track_diag medians).",
    "Joint ranges on cmu_05_12 (56 / 18, friction 1): rapier stopped only the revolute joints, and in the "
    "toe stands (2-4.5 s and 6-8.4 s) the robot's left ankle yaw left its ±0.4 rad range, to 1.1 rad at "
    "2.55 s and 2.1 rad at 4.05 s, while the reference held it at the limit (0.40 rad for most of the "
    "clip: the retarget clamps a foot heading the leg cannot give). Every joint now stops at its range: "
    "the vendored rapier limits a spherical joint's Euler angles (`vendor/README.md`, item 6). The "
    "references rest on stops (both ankle yaws at ±0.4 and the waist pitch at -0.5 on cmu_02_05), which "
    "(4.8) knows nothing of, so each desired joint acceleration is clipped to the constant acceleration "
    "that reaches its stop at the horizon `TrackerConfig::stop_horizon` = 0.1 s. track_diag medians over "
    "frictions 0.8-1.2 (56 / 18; clip length): cmu_05_12 (11.3 s) 9.3 s without stops, 5.1 s with stops, "
    "7.9 s with stops and the clip (2.5 s at a 0.05 or 0.25 s horizon); cmu_02_05 (15.4 s) 15.3 -> 15.1 ->"
    " 15.1 s; the punch (2.1 s) 0.84 -> 1.01 s, the walk (1.27 s) 1.02 -> 1.23 s and cmu_07_02 (2.7 s) "
    "0.37 -> 0.72 s with both. Unguarded at 49 / 20, cmu_02_05 reached its end at 5 of 5 frictions without"
    " stops, 1 with stops and 0 with the clip (falls at 15.2-15.4 s); at 42 / 20 with the clip, 4 of 5. "
    "Guarded, 5 of 5 throughout.",
    "Tried, not kept: bringing the pelvis down where a planted foot's leg, at full stretch, leaves it above "
    "the floor (cmu_05_12's right foot hung 27 mm up at 1.0-1.1 s and 13 mm at 6.7-6.9 s while the mocap "
    "had it planted). The reference then lands that foot at 0.98 s instead of 1.2 s, but with kp 100 the "
    "tracker fell at 2.7 s instead of 8.0 s on cmu_05_12 (median), cmu_07_02 0.29 -> 0.45 s, the walk "
    "0.90 -> 0.78 s, cmu_02_05 12.8 -> 12.2 s. Capping the base's PD feedback (linear 1-4 m/s², angular "
    "5-20 rad/s²) cut the clips short too (cmu_02_05 1.1-12.4 s at one friction): the root needs that "
    "feedback.",
]


def plot_wrench(run: dict, title: str, path: pathlib.Path) -> None:
    """Six stacked panels of the left foot's wrench / (m g) against time: optimized red, simulated blue."""
    width, panel, margin = 720, 70, 46
    height = margin + 6 * panel + 24
    image = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(image)
    draw.text((margin, 6), title, fill="black")
    t = run["time"]
    span = max(t[-1] - t[0], 1e-9)
    weight = run["weight"]
    for c, name in enumerate(COMPONENTS):
        top = margin + c * panel
        opt = run["optimized"][:, 0, c] / weight
        sim = run["simulated"][:, 0, c] / weight
        both = np.concatenate([opt, sim])
        lo, hi = np.percentile(both, 1), np.percentile(both, 99)
        if hi - lo < 1e-3:
            lo, hi = lo - 0.05, hi + 0.05
        draw.rectangle([margin, top, width - 10, top + panel - 8], outline="gray")
        draw.text((4, top + panel / 2 - 12), name, fill="black")
        draw.text((4, top + panel / 2), f"{hi:+.2f}", fill="gray")

        def points(y, top=top, lo=lo, hi=hi):
            xs = margin + (t - t[0]) / span * (width - 10 - margin)
            ys = top + (panel - 8) * (1 - (np.clip(y, lo, hi) - lo) / (hi - lo))
            return list(zip(xs.tolist(), ys.tolist(), strict=True))

        draw.line(points(sim), fill=(40, 80, 220), width=1)
        draw.line(points(opt), fill=(220, 40, 40), width=1)
    draw.text(
        (margin, height - 18),
        f"time {t[0]:.2f}-{t[-1]:.2f} s; wrench / (m g); red optimized, blue simulated",
        fill="black",
    )
    image.save(path, optimize=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solver", default="algorithm1", choices=["algorithm1", "clarabel"])
    parser.add_argument("--clips", nargs="*", default=CLIPS)
    args = parser.parse_args()
    REPORTS.mkdir(exist_ok=True)
    rows, runs = [], {}
    for clip in args.clips:
        for reference, step1, guard, moment, (kp, kd) in SETTINGS:
            reached_all = []
            for friction in FRICTIONS:
                start = time.perf_counter()
                run = geta.baselines.track_clip(
                    solver=args.solver,
                    fall_guard=guard,
                    moment_weight=moment,
                    kp=kp,
                    kd=kd,
                    **STEP1[step1],
                    clip=clip,
                    friction=friction,
                    balance_reference=reference == "balanced",
                )
                if friction == 1.0:
                    wall, shown = time.perf_counter() - start, run
                reached_all.append(run["time"][-1])
            run = shown
            runs[clip, reference, step1, guard, moment, (kp, kd)] = run
            reached = run["time"][-1]
            ends = sum(t >= run["clip_duration"] - 0.01 for t in reached_all)
            wrench = np.sqrt(np.mean((run["optimized"] - run["simulated"]) ** 2, axis=0)) / run["weight"]
            joint = np.sqrt(np.mean(run["joint_error"] ** 2))
            root = np.sqrt(np.mean(run["root_error"] ** 2))
            feet = " | ".join(f"{wrench[f, :3].max():.3f} / {wrench[f, 3:].max():.3f}" for f in range(2))
            # The env terminates on a fall (or a pose error) and truncates at the clip's end, or earlier
            # when the simulation diverges.
            if run["fell"]:
                ended = "fell"
            elif reached >= run["clip_duration"] - 0.01:
                ended = "clip end"
            else:
                ended = "diverged"
            guarded = f"{np.mean(run['guard_weight'] > 0.5):.2f}" if guard else "off"
            rows.append(
                f"| {clip} | {run['clip_duration']:.2f} | {reference} | {step1} | {kp:g} / {kd:g} "
                f"| {guarded} | {moment} | {reached:.2f} | {ended} | {np.median(reached_all):.2f} "
                f"| {ends}/{len(FRICTIONS)} "
                f"| {joint:.3f} | {root:.3f} | {feet} | {wall:.1f} |"
            )
            print(rows[-1], flush=True)
    first = args.clips[0]
    plotted = SETTINGS[4]
    plot_wrench(
        runs[(first, *plotted)],
        f"{first}: left foot, optimized vs simulated ({args.solver}, {plotted[0]} reference, "
        f"step 1 {plotted[1]}, guard, m = {plotted[3]})",
        REPORTS / "tracking_wrench.png",
    )
    lines = [
        "# SOCP tracker on shipped clips (`python evals/eval_tracking.py`)",
        "",
        f"Solver `{args.solver}`, default `TrackerConfig` (mu 0.8, torque weight 1, "
        "1 cm sole margin), "
        "`geta/MocapTrack-v0` from the first frame, 2 ms control steps. `reference` is the kinematic "
        "retarget or the balanced one (the env's default); `step 1` is the print's (no preload, the "
        "reference's contacts trusted: `min_link_load=0`, `contact_gate=inf`) or ours (the defaults, "
        "`min_link_load=0.05`, `contact_gate=0.005`); `gains` are the PD gains kp / kd of (4.8) (the default "
        "56 / 18); `guard` is off, or the fraction of steps with the fall "
        "guard's blend weight above 0.5 (the robot then tracks the clip's first frame rather than the "
        "clip); `m` is step 1's moment weight (`TrackerConfig::moment_weight`, 1 the dissertation's norm). "
        "`reached` and the columns after `ends` are the run at floor friction 1 (the env's default): "
        "errors are RMS over the steps run, and the wrench columns give the largest component RMS of "
        "optimized minus simulated wrench per foot (forces / moments about the ankle) as a fraction of "
        "body weight (m g, and m g · 1 m), falling steps included. `median` and `ends` are over the "
        "frictions 0.8, 0.9, 1.0, 1.1 and 1.2.",
        "",
        "| clip | duration (s) | reference | step 1 | gains | guard | m | reached (s) | ended | median (s) "
        "| ends | joint RMS (rad) | root RMS (m) | left force / moment | right force / moment | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"![left-foot wrench of {first}](tracking_wrench.png)",
        "",
        "## Findings",
        "",
        *[f"- {n}" for n in NOTES],
        "",
    ]
    (REPORTS / "tracking.md").write_text("\n".join(lines))
    print(f"wrote {REPORTS / 'tracking.md'}")


if __name__ == "__main__":
    main()
