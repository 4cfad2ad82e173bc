"""Layers of the hierarchy: the observation layer and the context layers (SPEC section 5)."""

from hpsl.layers.base import Layer, LayerBase, LayerState, RunInfo
from hpsl.layers.context import (BayesianContextLayer, ClampedContextLayer, ClampedParams, ContextLayerBase,
                                 ContextParams, ContextState)
from hpsl.layers.messages import (
    UNDECIDED, Command, ContextMatch, EventPrediction, ExpectedObservation, LaserScan, Responsibility, RobotEvent,
    RobotPose, dominant_context,
)
from hpsl.layers.observation import ObservationLayer, ObservationParams, ObservationState
from hpsl.layers.order import OrderLayer, OrderParams, OrderState, split_composites
from hpsl.layers.psl_context import PSLContextLayer, PSLContextParams, PSLContextState, context_sequences
from hpsl.layers.switching import RecognitionLayer, SwitchingContextLayer, SwitchingParams, SwitchingState

__all__ = [
    "BayesianContextLayer", "ClampedContextLayer", "ClampedParams", "Command", "ContextLayerBase", "ContextMatch", "ContextParams", "ContextState",
    "EventPrediction", "ExpectedObservation", "LaserScan", "Layer", "LayerBase", "LayerState",
    "ObservationLayer", "ObservationParams", "ObservationState", "PSLContextLayer", "PSLContextParams",
    "PSLContextState", "Responsibility", "UNDECIDED", "dominant_context", "RobotEvent", "RobotPose", "RunInfo", "context_sequences",
    "RecognitionLayer", "SwitchingContextLayer", "SwitchingParams", "SwitchingState",
    "OrderLayer", "OrderParams", "OrderState", "split_composites",
]
