"""The PSL learners: pure numpy, no robot, no rerun."""
