"""swarmhive.logs: MCAP flight logs for Foxglove and Lichtblick."""

from swarmhive.logs.flight_log import FlightLog

__all__ = ["FlightLog"]
