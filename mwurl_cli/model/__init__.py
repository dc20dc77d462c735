"""Mazes and models: maze files, the tabular MDP and its exact evaluation, Gymnasium models, kernel building blocks."""
