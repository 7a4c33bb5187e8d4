"""The robot models, installed as the package data of ``pa_drake.models``."""
