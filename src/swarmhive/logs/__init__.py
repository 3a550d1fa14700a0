"""swarmhive.logs"""
