"""floats.analysis"""
