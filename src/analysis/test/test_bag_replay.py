"""replay: option values refused in one line; a damaged chunk is skipped, never a crash."""
import os

from analysis.bags import replay_cli
from analysis.bags.bag_reader import scan_bag
from analysis.graph.graph_launch import reserve_domain
import pytest
from test_bag_io import write_bag


@pytest.mark.parametrize('value', ['0', '-5', 'inf', 'nan'])
def test_nonsensical_max_rate_refused_in_one_line(tmp_path, capsys, value):
    with pytest.raises(SystemExit) as exc:
        replay_cli.main([str(tmp_path / 'any.mcap'), '--max-speed', '--max-rate', value])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2
    assert err == [f'replay: --max-rate must be a positive finite number of messages/s, '
                   f'got {float(value)}']


def test_negative_ack_timeout_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        replay_cli.main([str(tmp_path / 'any.mcap'), '--ack-timeout', '-1'])
    assert exc.value.code == 2
    assert '--ack-timeout must be >= 0' in capsys.readouterr().err


def test_damaged_chunk_skipped_and_named_never_success_without_subscriber(
        tmp_path, capsys, monkeypatch):
    """No subscriber: the intact messages are published, the chunk named, no success claimed."""
    bag = tmp_path / 'damaged.mcap'
    write_bag(bag, flights=(1, 2), chunk_size=64 * 1024)
    data = bytearray(bag.read_bytes())
    data[len(data) // 3] ^= 0x04
    bag.write_bytes(bytes(data))
    intact = len(scan_bag(bag).messages)
    with reserve_domain() as domain:
        for key, value in domain.env({}).items():
            if key.startswith('ROS_'):
                monkeypatch.setitem(os.environ, key, value)
        code = replay_cli.main([str(bag), '--max-speed', '--max-rate', '100000', '--quiet',
                                '--wait-subscribers', '0', '--ack-timeout', '0'])
    err = capsys.readouterr().err
    assert code == 1
    assert 'damaged' in err and 'skipped' in err
    assert f'NOT confirmed: {intact} of {intact} messages published' in err
    assert 'no subscriber' in err
