"""swarmhive.estimation"""
