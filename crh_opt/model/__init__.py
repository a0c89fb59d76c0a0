"""The mission model: the immutable `Scenario`, its file format, and the rules of the mission.

The lowest layer of the toolkit (it imports no other layer): scenario records and their
validation (`crh_opt.model.parse`), the mission state (`MissionState`), the reward (2)
(`reward`), the capture probability (5)/(12) and the proximity set (`capture_probability`,
`helpers_of`), exact disk entries (`first_entry_times`), and their compiled scalar twins
(`crh_opt.model.scalars`, imported on demand: it loads numba).
"""

from crh_opt.model.capture import capture_probability, helpers_of, step_probability
from crh_opt.model.geometry import first_entry_times, segments_enter_disks
from crh_opt.model.parse import load_scenario, parse
from crh_opt.model.reward import reward
from crh_opt.model.scenario import (
    CAPTURE_FIELDS,
    DEFAULT_COMMIT_RANGE,
    FORMAT,
    PAPER_CAPTURE,
    CaptureOverride,
    CaptureTable,
    ControllerConfig,
    Motion,
    PairCapture,
    Scenario,
    Target,
    Vehicle,
)
from crh_opt.model.state import MissionState

__all__ = [
    "CAPTURE_FIELDS",
    "DEFAULT_COMMIT_RANGE",
    "FORMAT",
    "PAPER_CAPTURE",
    "CaptureOverride",
    "CaptureTable",
    "ControllerConfig",
    "MissionState",
    "Motion",
    "PairCapture",
    "Scenario",
    "Target",
    "Vehicle",
    "capture_probability",
    "first_entry_times",
    "helpers_of",
    "load_scenario",
    "parse",
    "reward",
    "segments_enter_disks",
    "step_probability",
]
