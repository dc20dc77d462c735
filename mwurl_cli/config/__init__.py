"""What a config asks for: YAML and overrides validated into a `Config`, a sweep's points, and the plan of tasks."""
