"""Run every benchmark and print one table: ``python -m benchmarks``."""

from benchmarks import core_speed


def main() -> None:
    """Run the suite."""
    print(core_speed.report(core_speed.run()))


if __name__ == "__main__":
    main()
