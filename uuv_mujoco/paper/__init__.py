"""The paper's mathematics: pure numpy, no mujoco."""
