"""Tools above the services: the command line, the launcher, status, replay, evaluation, code generation."""
