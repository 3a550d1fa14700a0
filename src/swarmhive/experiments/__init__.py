"""swarmhive.experiments"""
