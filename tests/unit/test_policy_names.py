"""The shipped policies by name (kcs_drl_agent.controller.resolve_policy), as the agent's
`model` parameter and the controller class take them."""
from __future__ import annotations

import pytest

from kcs_drl_agent.controller import (DDPGController, default_policy_path, resolve_policy,
                                      shipped_policies)
from kcs_drl_agent.policy import PolicyLoadError


def test_the_shipped_policies_are_listed_by_name_with_their_groups():
    shipped = shipped_policies()
    assert {'ddpg_paper', 'sac_paper'} <= set(shipped), shipped
    for name, meta in shipped.items():
        assert meta.suffix == '.json' and meta.with_suffix('.safetensors').is_file(), name
        assert meta.with_suffix('').as_posix().endswith(name)
    assert all(name.startswith('groups/') for name in shipped if '/' in name)


def test_a_name_a_path_and_nothing_resolve_to_their_policy(tmp_path):
    assert resolve_policy('sac_paper') == shipped_policies()['sac_paper']
    assert resolve_policy('') == default_policy_path()
    path = shipped_policies()['ddpg_paper']
    assert resolve_policy(str(path)) == path
    assert resolve_policy(str(path.with_suffix(''))) == path.with_suffix('')   # the stem
    assert DDPGController.from_file(resolve_policy('sac_paper')).source.endswith(
        'sac_paper.json')


def test_a_missing_policy_lists_the_shipped_names(tmp_path):
    with pytest.raises(PolicyLoadError) as info:
        resolve_policy('sac_papr')
    text = str(info.value)
    assert text.startswith('sac_papr: no such policy file, nor a shipped policy name')
    for name in shipped_policies():
        assert name in text, name
    with pytest.raises(PolicyLoadError, match='shipped: .*ddpg_paper'):
        resolve_policy(str(tmp_path / 'nothing_here.json'))
