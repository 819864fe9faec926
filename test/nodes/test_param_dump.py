"""Every node's parameter tree survives ``ros2 param dump`` -> ``--params-file`` (issue 8 item 6).

ros2cli is not on PyPI, so this does what ``ros2 param dump`` does (ros2param's dump verb): it
lists the names over the node's ``list_parameters`` service, reads every value with
``get_parameters``, and nests the dotted names with the verb's ``insert_dict`` rule (a name
that is both a value and a prefix, like the impedance node's former stray ``reference`` beside
``reference.type``, makes the verb crash; here it fails the test). The YAML file, in the
verb's layout ``{node: {ros__parameters: {...}}}``, is then loaded into a fresh node process
with ``--params-file``, which must start and report the same values.
"""

from __future__ import annotations

from typing import Any

import pytest
import yaml
from rcl_interfaces.srv import ListParameters

import sea_msgs_py as contract
from sea_node_harness import NODE_NAMES

ROLES = ("driver", "controller", "impedance")


def insert_dict(tree: dict[str, Any], key: str, value: Any) -> None:
    """ros2param dump's rule: split at the first '.', descend (a value in the way is an error)."""
    head, _, rest = key.partition(".")
    if not rest:
        if head in tree:
            raise AssertionError(f"parameter {key!r} is both a value and a prefix")
        tree[head] = value
        return
    sub = tree.setdefault(head, {})
    if not isinstance(sub, dict):
        raise AssertionError(
            f"parameter {head!r} is both a value ({sub!r}) and a prefix (of {key!r}): ros2 param dump crashes"
        )
    insert_dict(sub, rest, value)


def dump(probe, node: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """(flat values, ros2 param dump document) of ``node``."""
    names = sorted(
        probe.call(
            ListParameters, f"{contract.NAMESPACE}/{node}/list_parameters", ListParameters.Request()
        ).result.names
    )
    values = probe.get_params(node, names)
    tree: dict[str, Any] = {}
    for name in names:
        insert_dict(tree, name, values[name])
    return values, {f"{contract.NAMESPACE}/{node}": {"ros__parameters": tree}}


@pytest.mark.parametrize("role", ROLES)
def test_parameter_tree_dumps_and_loads_back(make_suite, probe, tmp_path, role) -> None:
    node = NODE_NAMES[role]
    suite = make_suite("sea_linear_mrac_ipc.yaml", roles=(role,), activate=False)
    values, document = dump(probe, node)
    if role == "impedance":  # the stray 'reference' was accepted by ros2 param set and used as the reference
        [result] = probe.set_params(node, {"reference": 0.01})
        assert not result.successful
    suite.stop()
    path = tmp_path / f"{node}.yaml"
    path.write_text(yaml.safe_dump(document, default_flow_style=False))
    make_suite(str(path), roles=(role,), activate=False)
    reloaded, _ = dump(probe, node)
    assert reloaded == values
