


def episode_file(folder, episode_id: str, suffix: str):
    """``<folder>/<episode_id><suffix>``, the id made safe for a file name (a recording's or a
    picture's path)."""
    from pathlib import Path

    from polo.rundir import safe_name

    return Path(folder) / f"{safe_name(episode_id)}{suffix}"
