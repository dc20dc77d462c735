"""The results folder: its files and CSV logs, the manifest, checkpoints, and the checks that account for every row."""
