"""swarmhive.vision"""
