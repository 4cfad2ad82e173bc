"""Layers of the hierarchy: the observation layer and the context layers (SPEC section 5)."""

from hpsl.layers.base import Layer, LayerBase, LayerState, RunInfo
from hpsl.layers.context import BayesianContextLayer, ContextLayerBase, ContextParams, ContextState
from hpsl.layers.messages import (
    Command, ContextMatch, EventPrediction, ExpectedObservation, LaserScan, Responsibility, RobotEvent, RobotPose,
)
from hpsl.layers.observation import ObservationLayer, ObservationParams, ObservationState
from hpsl.layers.psl_context import PSLContextLayer, PSLContextParams, PSLContextState, context_sequences

__all__ = [
    "BayesianContextLayer", "Command", "ContextLayerBase", "ContextMatch", "ContextParams", "ContextState",
    "EventPrediction", "ExpectedObservation", "LaserScan", "Layer", "LayerBase", "LayerState",
    "ObservationLayer", "ObservationParams", "ObservationState", "PSLContextLayer", "PSLContextParams",
    "PSLContextState", "Responsibility", "RobotEvent", "RobotPose", "RunInfo", "context_sequences",
]
