"""Compound closed-vector-loop kinematics of the wheel loader front-end mechanism."""
