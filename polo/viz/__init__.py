


def episode_file(folder, episode_id: str, suffix: str):
    """``<folder>/<episode_id><suffix>``, the id made safe for a file name (a recording's or a
    picture's path)."""
    from pathlib import Path

    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in episode_id)
    return Path(folder) / f"{safe}{suffix}"
