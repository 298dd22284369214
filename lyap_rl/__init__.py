"""lyap_rl: formally checked variable-time-step reinforcement learning."""
__version__ = "0.1.0"
