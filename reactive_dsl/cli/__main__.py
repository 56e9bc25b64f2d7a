"""``python -m reactive_dsl.cli``."""

from reactive_dsl.cli import main

main()
