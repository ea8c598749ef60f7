"""Control layers 1-3 of the hybrid fly-by-wire controller: angle cascade with mixer, height automaton, position PDT1."""
