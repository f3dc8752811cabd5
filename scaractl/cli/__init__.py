"""The command line: thin commands over the library, Rich tables apart from them."""
