"""One thin module per subcommand (parse options, call one library function, present).

A module whose name does not start with ``_`` and that defines ``command`` is a subcommand
(``estimate_door.py`` → ``mrrtool estimate-door``)."""
