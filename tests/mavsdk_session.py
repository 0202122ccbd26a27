"""MAVSDK (the PyPI ``mavsdk`` package, its own C++ MAVLink stack) connected to a real
sitl + fc pair as a ground station: ``session`` starts the pair, waits for the autopilot
and yields the plugins asked for, then tears them down in the order MAVSDK needs (plugins
and system before the Mavsdk instance, or it aborts)."""
from __future__ import annotations

import contextlib

from mavsdk import ComponentType, Configuration, Mavsdk

from tests.pairs import pair


@contextlib.contextmanager
def session(instance: int, tmp_path, plugins: tuple, sim_args: tuple = ()):
    """(plugin(system) for each plugin class) on a new pair of ``instance``."""
    with pair(instance, tmp_path, sim_args=sim_args, connect=False):
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        sdk.add_any_connection(f"udpin://0.0.0.0:{14550 + 10 * instance}")
        system = sdk.first_autopilot(20.0)
        assert system is not None, "MAVSDK found no autopilot within 20 s"
        made = [plugin(system) for plugin in plugins]
        try:
            yield made
        finally:
            del made, system
            sdk.destroy()
