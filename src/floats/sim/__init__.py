"""floats.sim"""
