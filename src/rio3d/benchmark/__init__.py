"""The re-localization benchmark: metric definitions, predictions files, the evaluator,
the tables of the paper and the benchmark runner."""

from rio3d.benchmark.evaluate import Evaluation, InstanceResult, evaluate
from rio3d.benchmark.metrics import THRESHOLDS, PoseError, best_pose_error, pose_error, summarize
from rio3d.dataset.predictions import Prediction, read_predictions, write_predictions

__all__ = [
    "THRESHOLDS",
    "Evaluation",
    "InstanceResult",
    "PoseError",
    "Prediction",
    "best_pose_error",
    "evaluate",
    "pose_error",
    "read_predictions",
    "summarize",
    "write_predictions",
]
