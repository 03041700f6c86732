"""Tandem host tools: log inspection, CAN, parameters."""
