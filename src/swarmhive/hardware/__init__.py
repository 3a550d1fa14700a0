"""swarmhive.hardware"""
