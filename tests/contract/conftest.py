from integration.serverkit import deployment  # noqa: F401  (fixture)
