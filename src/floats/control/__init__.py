"""floats.control"""
