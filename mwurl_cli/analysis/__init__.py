"""Results read back: the comparison and its summary, a sweep's tables, statistics over seeds, export."""
