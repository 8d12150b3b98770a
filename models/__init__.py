"""models: batched exact GP regression, the learner of Akins et al. (cost-aware active learning).

`GPLearner(PAPER)` is the paper's learner (gpytorch `ExactGP`, refit from defaults with 100 Adam
steps); `GPLearner(FAST)` is the same model on a plain-torch backend, warm-started and fitted
by per-member BFGS. Both fit
`B` independent data sets at once. This package knows nothing of robots or of `costal`.
Importing it does no work beyond importing torch and gpytorch.
"""

from .config import FAITHFUL, FAST, PAPER, PRESETS, FitConfig, preset
from .errors import ModelError, ModelFitError, ModelInputError
from .exact_gp import PaperExactGP
from .fitted import FittedGP
from .hyperparameters import Hyperparameters
from .learner import GPLearner, Learner, fit_sequential
from .prediction import Prediction
from .threads import configure_threads

__all__ = [
    "FAITHFUL",
    "FAST",
    "PAPER",
    "PRESETS",
    "FitConfig",
    "FittedGP",
    "GPLearner",
    "Hyperparameters",
    "Learner",
    "ModelError",
    "ModelFitError",
    "ModelInputError",
    "PaperExactGP",
    "Prediction",
    "configure_threads",
    "fit_sequential",
    "preset",
]
