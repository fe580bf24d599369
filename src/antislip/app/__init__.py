"""The command line and scenario files: schema, validation, TOML writing, runner, CLI."""
