"""pa-drake: progressive automation of periodic movements on Drake."""

__version__ = "0.1.0"
