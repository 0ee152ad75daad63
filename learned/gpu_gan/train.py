"""Trains the gpu_gan upsampler: learned/upsampling/training.py with the gpu_gan network and losses
(`scripts/train gpu_gan --help` lists the options)."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))

from learned.upsampling import training  # noqa: E402

if __name__ == "__main__":
    training.main("gpu_gan")
