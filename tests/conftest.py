"""Shared pytest configuration: headless matplotlib, no network."""

import matplotlib

matplotlib.use("Agg")
