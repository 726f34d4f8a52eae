"""``reindex BAG``: rewrite a footerless, truncated or damaged bag into a complete one.

Like ``ros2 bag reindex``, for the bags a killed recorder leaves (no summary, no footer, no
metadata.yaml): every message :mod:`analysis.bags.bag_reader` can still read (intact chunks, in
file order) is written again with :class:`analysis.bags.bag_writer.BagWriter` (same topics, types,
offered QoS, log and publish times), so mcap's seeking reader and ``rosbags`` open the result.
A rosbag2 directory is rewritten in place: its MCAP files become one ``<name>_0.mcap`` plus a
fresh ``metadata.yaml``; a ``.mcap`` file is rewritten as itself. The original files are kept
beside, renamed ``<file>.orig`` (never overwritten: an existing ``.orig`` is refused).
"""
import argparse
import os
import pathlib
import shutil
import sys

import yaml

from analysis.bags import bag_reader, bag_writer


def reindex(path: str | os.PathLike, compression: str = 'zstd') -> tuple[int, list[str]]:
    """Rewrite the bag at ``path``; return (messages written, problems found reading it).

    Raises FileNotFoundError for a missing bag, FileExistsError if a ``.orig`` backup or the
    temporary output already exists, ValueError if nothing at all could be read.
    """
    path = pathlib.Path(path)
    files = bag_reader.mcap_files(path)
    scan = bag_reader.scan_bag(path)
    if not scan.channels:
        raise ValueError(f'{path}: no readable channel: nothing to reindex'
                         + (f' ({scan.problems[0]})' if scan.problems else ''))
    directory = path.parent if path.name == 'metadata.yaml' else path
    backups = [f.with_name(f.name + '.orig') for f in files]
    existing = [str(b) for b in backups + [directory / 'metadata.yaml.orig'] if b.exists()]
    if existing:
        raise FileExistsError(f'backup {existing[0]} already exists (never overwritten)')
    if directory.is_dir():
        target = directory / f'{directory.name}_0.mcap'
        tmp = directory.with_name(f'{directory.name}.reindex')
    else:
        target = directory
        tmp = directory.with_name(f'{directory.stem}.reindex.mcap')
    writer = bag_writer.BagWriter(tmp, compression=compression)
    try:
        for topic, info in scan.channels.items():
            writer.add_topic(topic, info['type'],
                             info['metadata'].get('offered_qos_profiles', ''))
        for raw in scan.messages:
            writer.write(raw.topic, raw.data, raw.log_time, raw.publish_time)
    finally:
        writer.close()
    for file, backup in zip(files, backups, strict=True):
        file.rename(backup)
    if directory.is_dir():
        (tmp / f'{tmp.name}_0.mcap').rename(target)
        metadata = writer.metadata()
        info = metadata['rosbag2_bagfile_information']
        info['relative_file_paths'] = [target.name]
        info['files'][0]['path'] = target.name
        old = directory / 'metadata.yaml'
        if old.exists():
            old.rename(directory / 'metadata.yaml.orig')
        (tmp / 'metadata.yaml').unlink()
        (directory / 'metadata.yaml').write_text(yaml.safe_dump(metadata, sort_keys=False))
        shutil.rmtree(tmp)
    else:
        tmp.rename(target)
    return sum(writer.counts.values()), scan.problems


def main(argv=None) -> int:
    """Entry point of ``reindex``."""
    parser = argparse.ArgumentParser(
        prog='reindex', description='Rewrite a bag whose recorder was killed (no footer, no '
        'metadata.yaml) or that is truncated or damaged into a complete MCAP bag with '
        'metadata.yaml; the originals are kept as <file>.orig.')
    parser.add_argument('bag', help='bag path: a rosbag2 bag directory or a .mcap file')
    parser.add_argument('--compression', choices=sorted(bag_writer.COMPRESSION),
                        default='zstd', help='chunk compression of the output (default zstd)')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        count, problems = reindex(args.bag, args.compression)
    except (OSError, ValueError) as exc:
        print(f'reindex: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    for problem in problems:
        print(f'reindex: read: {problem}', file=sys.stderr)
    print(f'reindex: {args.bag}: wrote {count} messages')
    return 0


if __name__ == '__main__':
    sys.exit(main())
