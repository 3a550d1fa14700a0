"""swarmhive.planning"""
