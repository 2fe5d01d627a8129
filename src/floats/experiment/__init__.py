"""floats.experiment"""
