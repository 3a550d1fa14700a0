"""SwarmHive: a heterogeneous drone swarm landing in formation on a moving ground robot."""

__version__ = "0.1.0"
