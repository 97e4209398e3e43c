"""The benchmark's compact block and the sweep matrices over it: their keys, types and ranges. The generic
loader checks a ``benchmark:`` block against ``BENCHMARK`` before ``expand`` turns it into an explicit
scenario, and every block of a sweep's ``matrix`` against ``MATRIX_BLOCK`` before the first run starts."""

from __future__ import annotations

from ..excitation import KINDS
from ..schema_types import Choice, Flag, ListOf, Mapping, Number, OneOf, Tagged, Text
from .building_cases import BUILDING_CASES
from .expand import CHIRPS, COMMAND_COUPLINGS, CONFIGURATIONS, CONTROLLERS, RECORDS, STRUCTURES
from .safety import LIMIT_TEXTS, TRACKING_FOR

SEED = Number(description="perturbation seed: the plant's parameters drawn from the benchmark's distributions",
              integer=True, minimum=0)
FIELDS = {
    "structure": Choice(description="the reference structure", options=tuple(STRUCTURES),
                        default="damaged_with_damper"),
    "case": Choice(description="partitioning (building) case", options=tuple(BUILDING_CASES), default=4),
    "excitation": OneOf(description=f"ground motion: a record ({', '.join(RECORDS)}, or <name>.csv in "
                        f"$RTHS_DATA_DIR/ground_motions), a chirp ({', '.join(CHIRPS)}) or an excitation entry; "
                        f"every one is scaled by the benchmark's 0.4 unless the entry gives its own scale",
                        alternatives=(Text(meaning="the name of a record or a chirp"),
                                      # one ground acceleration: the kinds of one channel (no trajectory)
                                      Tagged(variants={k: v.schema(k) for k, v in KINDS.items()
                                                       if v.channels == ("",)})),
                        default="chirp_0.1_40"),
    "plant": OneOf(description="the nominal plant or a perturbed one", default="nominal", alternatives=(
        Choice(options=("nominal",)), SEED, Mapping(fields={"perturbation_seed": SEED}, required=("perturbation_seed",),
                                                   mergeable=False))),
    "controller": Choice(description="adaptive_smc (the seed method), smc (V-SMC) or pi_p (the benchmark's sample "
                         "controller)", options=CONTROLLERS, default="adaptive_smc"),
    "configuration": Choice(description="controller and damper settings: paper, or paper_calibrated (calibrated to "
                            "the published tables)", options=tuple(CONFIGURATIONS), default="paper"),
    "noise_seeds": Mapping(description="seeds of the plant's measurement noise", mergeable=False,
                           fields={"x": Number(integer=True, minimum=0, description="displacement noise seed"),
                                   "F": Number(integer=True, minimum=0, description="force noise seed")},
                           required=("x", "F"), default={"x": 1, "F": 2}),
    "command_coupling": Choice(description="u: the plant filters the adjusted command; u_held: u held over each "
                               "step; y_gc_held: the actuator command, held (a D/A; pi_p's only choice)",
                               options=COMMAND_COUPLINGS, default="u"),
    "inner_rate": Number(description="controller and plant exchange N times per step of tau (multi-rate)",
                         integer=True, minimum=1, default=1),
    "damper_voltage": Number(description="MR damper voltage (V) of the plant and the reference structure alike",
                             minimum=0, default=1.0, meaning="a number of volts >= 0"),
    "tune": Text(description="an identification result (rths identify) whose parameters the controller uses; "
                             "relative to the scenario file", meaning="a path to an identification .json"),
    "limits": Mapping(description="abort interlocks, on by default when the plant is not the built-in one (given here: "
                      "on for any plant); a limit, true (the default) or false (off)", fields={
                          **{key: OneOf(description=text, alternatives=(Number(exclusive_minimum=0), Flag()),
                                        meaning="a limit > 0, true or false") for key, text in LIMIT_TEXTS.items()},
                          "tracking_for": Number(description="s the tracking error must hold to trip", minimum=0,
                                                 default=TRACKING_FOR)}),
}
BENCHMARK = Mapping(description="the compact benchmark block: expanded into FMUs, values, excitation and wiring "
                    "(explicit sections of the file are merged over the expansion)", fields=FIELDS)
MATRIX_BLOCK = Mapping(description="coordinate: [values]; the runs are the product of the values",
                       fields={k: ListOf(item=t, min_items=1, description=t.description) for k, t in FIELDS.items()},
                       min_items=1, mergeable=False)
