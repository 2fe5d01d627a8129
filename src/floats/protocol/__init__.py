"""floats.protocol"""
