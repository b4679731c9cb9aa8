"""Window classifiers; importing a module registers its methods with ``classifiers.make``."""

from classifiers.models import baselines, bp_network, mlp  # noqa: F401  (registration)
from classifiers.models.baselines import RFTDFClassifier, SVMFFTClassifier, TDFSVMClassifier
from classifiers.models.bp_network import Bai2019Classifier, BPNetwork
from classifiers.models.mlp import Sarcevic2023Classifier

__all__ = [
    "BPNetwork", "Bai2019Classifier", "RFTDFClassifier", "SVMFFTClassifier",
    "Sarcevic2023Classifier", "TDFSVMClassifier",
]
