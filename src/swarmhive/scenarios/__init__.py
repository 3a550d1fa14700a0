"""Scenario files shipped with SwarmHive; `paper.yaml` is the embedded default."""
