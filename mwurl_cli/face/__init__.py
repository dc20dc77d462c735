"""What a person sees: progress, the summary table, rich renderables, the human rating session."""
