"""Orchestration: suites (TOML) -> tasks -> executor -> SQLite store -> report / gate."""
