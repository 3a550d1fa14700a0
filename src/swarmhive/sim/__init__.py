"""swarmhive.sim"""
