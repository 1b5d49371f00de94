"""Run the bag tools: ``python -m wheel_loader_kinematics.bag record|play|replay|reindex ARGS``."""

import sys

from wheel_loader_kinematics.bag import player_main, recorder_main, replay_main
from wheel_loader_kinematics.bag.reindex import reindex_main

_COMMANDS = {'record': recorder_main, 'play': player_main, 'replay': replay_main,
             'reindex': reindex_main}


def main(argv: list[str] | None = None) -> int:
    """Dispatch to bag_recorder, bag_player, the offline replay or reindex."""
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in _COMMANDS:
        print('usage: python -m wheel_loader_kinematics.bag {record,play,replay,reindex} ...',
              file=sys.stderr)
        return 2
    return _COMMANDS[argv[0]](argv[1:])


if __name__ == '__main__':
    sys.exit(main())
