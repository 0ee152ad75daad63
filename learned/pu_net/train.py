"""Trains the pu_net upsampler: learned/upsampling/training.py with the pu_net network and losses
(`scripts/train pu_net --help` lists the options)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from learned.upsampling import training  # noqa: E402

if __name__ == "__main__":
    training.main("pu_net")
