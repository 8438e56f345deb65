"""NARX neural-network predictor: data, training (LM / Adam / L-BFGS in torch), CasADi export."""

from .data import Excitation, NARXDataset, generate_dataset
from .evaluate import h_step_metrics
from .narx import MLP, NARXPredictor, build_regressors, regressor_indices, regressor_size
from .train import TrainResult, train_mlp, train_predictor

__all__ = ["MLP", "NARXPredictor", "build_regressors", "regressor_size", "regressor_indices", "NARXDataset", "Excitation",
           "generate_dataset", "train_predictor", "train_mlp", "TrainResult", "h_step_metrics"]
