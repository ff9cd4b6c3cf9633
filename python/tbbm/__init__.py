"""Timoshenko Beam Bond Model (Brown, Chen & Ooi 2014): reference engine, scenes and host drivers."""
__version__ = "0.1.0"
