"""Flight phases and the ground-station controller, and the backend interface they fly through."""
