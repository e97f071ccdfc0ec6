from e2e.godotkit import deployment  # noqa: F401  (fixture of the Godot display tests)
