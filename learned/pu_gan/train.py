"""Trains the pu_gan upsampler: learned/upsampling/training.py with the pu_gan network and losses
(`scripts/train pu_gan --help` lists the options)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from learned.upsampling import training  # noqa: E402

if __name__ == "__main__":
    training.main("pu_gan")
