"""A scene's request at the writer's edge: options validated there once, or taken as the caller validated them."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from graphwrit3r.model.generation.scene_run import SceneRequest
from graphwrit3r.schemas import GenerateOptions


def test_validated_options_are_taken_as_they_are():
    options = GenerateOptions(max_objects=2)
    request = SceneRequest.of({"options": options})
    assert request.options is options
    assert SceneRequest.of(request) is request


def test_a_mapping_of_options_is_validated_at_the_edge():
    assert SceneRequest.of({"options": {"max_objects": 2}}).options == GenerateOptions(max_objects=2)
    assert SceneRequest.of({}).options == GenerateOptions()
    with pytest.raises(ValidationError):
        SceneRequest.of({"options": {"max_objects": -1}})
