"""Write the shipped scenes (``models/scenes/*.xml``) from ``crawler_env.model.scenes``.

Usage: ``python scripts/write_scenes.py`` (each scene at its default width and seed 0).
"""

from crawler_env.model.scenes import write_scenes

if __name__ == "__main__":
    for path in write_scenes():
        print(path)
