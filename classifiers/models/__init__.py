"""Window classifiers; importing a module registers its methods with ``classifiers.make``."""

from classifiers.models import baselines, bp_network, deep, fusion, mlp, tcn  # noqa: F401
from classifiers.models.baselines import RFTDFClassifier, SVMFFTClassifier, TDFSVMClassifier
from classifiers.models.bp_network import Bai2019Classifier, BPNetwork
from classifiers.models.deep import CNN1DClassifier, LSTMClassifier, TransformerClassifier
from classifiers.models.fusion import Fusion2025
from classifiers.models.mlp import Sarcevic2023Classifier
from classifiers.models.tcn import TCNClassifier

__all__ = [
    "BPNetwork", "Bai2019Classifier", "CNN1DClassifier", "Fusion2025", "LSTMClassifier",
    "RFTDFClassifier", "SVMFFTClassifier", "Sarcevic2023Classifier", "TCNClassifier",
    "TDFSVMClassifier", "TransformerClassifier",
]
