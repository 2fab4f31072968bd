"""Other robots on the field (filled in below)."""


def add_other_robots(world, config: dict) -> dict:
    return {}
