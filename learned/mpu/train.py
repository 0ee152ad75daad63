"""Trains the mpu upsampler: learned/upsampling/training.py with the mpu network and losses
(`scripts/train mpu --help` lists the options)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from learned.upsampling import training  # noqa: E402

if __name__ == "__main__":
    training.main("mpu")
