"""Detection adapters: perception object lists -> ego-frame :class:`Objects`.

``get_adapter(name)`` returns the adapter for the node's ``detections_type`` parameter:

* ``derived_object_msgs``: ``derived_object_msgs/ObjectArray`` (CARLA bridge), see
  :mod:`.derived_objects`, and straight from its CDR bytes, :mod:`.derived_objects_cdr`;
* ``vision_msgs``: ``vision_msgs/Detection3DArray`` (4.1.1), see :mod:`.vision`;
* ``autoware_perception_msgs``: ``TrackedObjects`` (1.12), see :mod:`.autoware` (the real
  package, or the re-declaration in ``interfaces/`` where it is absent).

Adding a family = one module with a converter to :class:`FramedObjects` and one
:func:`register_adapter` call below.
"""

from msg_adapters.detections import autoware, derived_objects_cdr, vision
from msg_adapters.detections.base import (
    DetectionAdapter,
    FramedObjects,
    RejectedObjectError,
    adapter_names,
    get_adapter,
    register_adapter,
)

register_adapter(derived_objects_cdr.ADAPTER)
register_adapter(vision.ADAPTER)
register_adapter(autoware.ADAPTER)

__all__ = [
    "DetectionAdapter",
    "FramedObjects",
    "RejectedObjectError",
    "adapter_names",
    "get_adapter",
    "register_adapter",
]
