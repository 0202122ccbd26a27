"""The paper's control laws as a library with no I/O (numpy/scipy only).

Frame: the paper's z-up world, body x forward, y left, z up. No NED here.
"""
from fc.control.controller import Controller, Memory
from fc.control.gains import load_gains
from fc.control.mixer import mix
from fc.control.model import ControlModel
from fc.control.types import ControlOutput, Reference, State

__all__ = ["Controller", "Memory", "load_gains", "mix", "ControlModel", "ControlOutput", "Reference", "State"]
