"""The command line: the only room that knows arguments, terminals and exit codes.

- :mod:`~cartpend_ocp.cli.main`: the parser and :func:`~cartpend_ocp.cli.main.main`;
- :mod:`~cartpend_ocp.cli.commands`: what each subcommand does;
- :mod:`~cartpend_ocp.cli.terminal`: what it prints for people.
"""
