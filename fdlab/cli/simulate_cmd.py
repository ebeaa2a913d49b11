"""``fdlab simulate`` and ``fdlab curve`` (filled in by the simulator work)."""

COMMANDS: list = []
