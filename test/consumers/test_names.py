"""The constants-to-words helper matches the generated importance_msgs constants."""

from __future__ import annotations

import math

import pytest
from importance_msgs.msg import ImportanceAlert, ObjectImportance

from importance_node.consumers import names
from importance_node.consumers.alert_logic import Level


def _constants(cls: type, prefix: str) -> dict[str, int]:
    return {k[len(prefix) :]: getattr(cls, k) for k in dir(cls) if k.startswith(prefix)}


@pytest.mark.parametrize(
    ("prefix", "table"), [("CAUSE_", names.CAUSES), ("CLASS_", names.CLASSES)]
)
def test_every_msg_constant_has_its_name_and_words(prefix: str, table: dict) -> None:
    constants = _constants(ObjectImportance, prefix)
    assert constants, f"no {prefix} constants found on ObjectImportance"
    assert {value: name for name, value in constants.items()} == {
        value: entry[0] for value, entry in table.items()
    }


@pytest.mark.parametrize("object_class", [*names.CLASSES, 99])
def test_each_class_has_distinct_words_for_every_cause(object_class: int) -> None:
    words = [names.cause_words(value, object_class) for value in names.CAUSES]
    assert all(words) and len(set(words)) == len(words)


def test_lookups_and_unknown_values() -> None:
    vehicle = ObjectImportance.CLASS_VEHICLE
    assert names.cause_name(ObjectImportance.CAUSE_OBJECT_HARD_STOP) == "OBJECT_HARD_STOP"
    assert names.cause_words(ObjectImportance.CAUSE_OBJECT_HARD_STOP, vehicle) == (
        "if it brakes hard")  # fmt: skip
    assert names.class_name(ObjectImportance.CLASS_PEDESTRIAN) == "PEDESTRIAN"
    assert names.class_words(ObjectImportance.CLASS_CYCLIST) == "cyclist"
    assert names.cause_name(200) == "CAUSE_200" and names.cause_words(200) == "unknown cause 200"
    assert names.class_words(99) == "object" and names.class_name(99) == "CLASS_99"


# Vehicle manoeuvres a pedestrian or a cyclist does not do (a cyclist may brake).
VEHICLE_WORDS = {ObjectImportance.CLASS_PEDESTRIAN: ("lane", "brake", "drive"),
                 ObjectImportance.CLASS_CYCLIST: ("lane", "drive")}  # fmt: skip
OBJECT_CAUSES = [v for k, v in _constants(ObjectImportance, "CAUSE_").items()
                 if k.startswith("OBJECT_")]  # fmt: skip


@pytest.mark.parametrize("object_class", sorted(VEHICLE_WORDS))
def test_pedestrians_and_cyclists_are_told_in_what_they_do(object_class: int) -> None:
    for cause in OBJECT_CAUSES:
        words = names.cause_words(cause, object_class)
        assert words.startswith("if they "), words
        assert not any(w in words for w in VEHICLE_WORDS[object_class]), words
    c = ObjectImportance
    assert names.cause_words(c.CAUSE_OBJECT_LANE_CHANGE_RIGHT, c.CLASS_PEDESTRIAN) == (
        "if they step out to their right")  # fmt: skip
    assert names.cause_words(c.CAUSE_OBJECT_LANE_CHANGE_LEFT, c.CLASS_CYCLIST) == (
        "if they swerve to their left")  # fmt: skip
    # The ego's own manoeuvres read the same whoever the object is.
    assert names.cause_words(c.CAUSE_EGO_HARD_STOP, object_class) == "if you brake hard"


def test_alert_levels_match_the_msg() -> None:
    assert _constants(ImportanceAlert, "LEVEL_") == {level.name: level.value for level in Level}


@pytest.mark.parametrize(
    ("degrees", "words"),
    [(0, "ahead"), (44, "ahead-left"), (90, "left"), (180, "behind"), (-180, "behind"),
     (-90, "right"), (-30, "ahead-right"), (-140, "behind-right")],
)  # fmt: skip
def test_bearing_words(degrees: float, words: str) -> None:
    assert names.bearing_words(math.radians(degrees)) == words


def test_bearing_words_of_nan() -> None:
    assert names.bearing_words(math.nan) == "somewhere"


def test_a_coasted_track_is_said_to_be_predicted_in_the_alert_and_on_the_hud() -> None:
    from importance_node.consumers.alert_logic import alert_text
    from importance_node.consumers.hud_frames import object_entry
    from importance_node.consumers.wire import alert_object

    item = ObjectImportance(id="7", object_class=1, importance=0.9, cause=2, unseen_s=0.35)
    item.pose.position.x = 12.0
    assert names.unseen_words(0.35) == "not seen for 0.3 s, predicted"  # 0.35 -> 0.3 (even)
    text = alert_text(Level.ADVISORY, alert_object(item))
    assert text.endswith(", not seen for 0.3 s, predicted")
    assert object_entry(item)["unseen_words"] == "not seen for 0.3 s, predicted"
    item.unseen_s = 0.0  # an object of the object list: no words
    assert "not seen" not in alert_text(Level.ADVISORY, alert_object(item))
    assert object_entry(item)["unseen_words"] == ""
    item.unseen_s = math.nan  # a bad value reads as a listed object
    assert alert_object(item).unseen_s == 0.0
