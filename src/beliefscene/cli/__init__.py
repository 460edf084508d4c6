"""The command line: the parser (``main``), the command handlers (``commands``) and the demo."""
