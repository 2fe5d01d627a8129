"""floats.fuzzy"""
