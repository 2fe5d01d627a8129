"""floats.envs"""
