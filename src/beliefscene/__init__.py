"""beliefscene: commonsense scene composition on Belief Scene Graphs."""

__version__ = "0.1.0"
