"""The command layer: the Typer app (:mod:`.app`: parses, calls one library function, prints), the console
entry point (:mod:`.entry`), and the back-ends of the commands that are not planning (``compare``,
``evaluate``, ``info``, ``batch``)."""
