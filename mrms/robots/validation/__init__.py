"""Validation of untrusted URDF files before Pinocchio sees them.

URDFs come from strangers, so mrms checks them itself, in three steps. Every
message has the form ``"<source>: <element>: <what is wrong>, got <value>"``.

1. :func:`read_urdf_bytes` and :func:`parse_urdf` refuse oversized, binary,
   malformed and hostile XML, and documents with more elements than the
   ``xml_elements`` limit (:mod:`mrms.limits`);
   :func:`check_description_bounds` then bounds the joints and links. A
   pre-scan of the raw text refuses every
   ``<!DOCTYPE`` and ``<!ENTITY`` (entity-expansion bombs, XXE, parameter
   entities, external DTDs) and XInclude *before* anything can be expanded.
   The document is then parsed by an expat parser whose DTD, entity and
   external-reference handlers all refuse, so nothing is ever fetched from
   the file system or the network.
2. :func:`validate_urdf_tree` checks the structure (a fixed-base serial
   chain), the physics (masses, inertia tensors), the shape sizes and the
   mesh references (no path may leave the allowed roots). It returns one
   :class:`Finding` per problem, and :func:`raise_for_errors` raises the
   first error as the matching :mod:`mrms.errors` exception.
3. :func:`check_model_masses` compares the model Pinocchio built with the XML
   masses, to catch masses the parser dropped without raising.

Policy for things real arm URDFs do. An ``<inertial>`` with mass 0 and an
all-zero tensor is a massless frame, the same as having no ``<inertial>``
(Panda, UR and Kinova mark their tool frames this way). A positive mass with
an all-zero tensor is a point mass, which gets a warning (TALOS's
force-torque sensor links). A branch is a warning only when at least two
child joints lead to movable joints (gripper fingers); fixed side branches to
frames do not count.

Finding codes. Errors:

* structure (:class:`~mrms.errors.URDFStructureError`): ``robot-name-missing``,
  ``no-links``, ``link-name-missing``, ``duplicate-link``, ``joint-name-missing``,
  ``duplicate-joint``, ``joint-type-missing``, ``joint-type-unsupported``
  (floating, planar), ``joint-type-unknown``, ``joint-parent-missing``,
  ``joint-child-missing``, ``link-multiple-parents``, ``several-roots``,
  ``cycle``, ``no-movable-joint``, ``origin-malformed``, ``origin-nonfinite``,
  ``axis-malformed``, ``axis-nonfinite``, ``axis-zero``, ``limit-missing``,
  ``limit-incomplete``, ``limit-malformed``, ``limit-nonfinite``,
  ``limit-negative``, ``limit-inverted``, ``geometry-malformed``,
  ``mesh-filename-missing``;
* physics (:class:`~mrms.errors.URDFPhysicsError`): ``inertial-duplicate``,
  ``mass-missing``, ``mass-malformed``, ``mass-nonfinite``, ``mass-nonpositive``,
  ``inertia-missing``, ``inertia-malformed``, ``inertia-nonfinite``,
  ``inertia-not-pd``, ``inertia-triangle``, and from :func:`check_model_masses`
  ``mass-zeroed``, ``mass-mismatch``, ``mass-total-mismatch`` (``origin-*``
  inside an ``<inertial>`` are physics errors too);
* ``mesh-escape`` (:class:`~mrms.errors.URDFSecurityError`) and
  ``mesh-missing`` (:class:`~mrms.errors.MeshNotFoundError`);
* ``root-not-robot`` (:class:`~mrms.errors.URDFSyntaxError`) and
  ``internal-error`` (:class:`~mrms.errors.URDFError`, a bug in this module).

Warnings: ``tree-branch``, ``massless-subtree``, ``inertia-point-mass``,
``mass-unmapped``.

What Pinocchio 4.1 (with urdfdom) does with bad input, as measured with
``pin.buildModelFromXML``:

* ``mass="0"`` is accepted silently, and the body gets mass 0.
* ``mass="-1"`` is accepted silently, and the negative mass is kept. A link
  merged through a fixed joint adds its mass to the parent body, so a -1 kg
  tool on a 1 kg link gives a body of 0 kg.
* ``mass="nan"``, ``"inf"``, ``"abc"``, ``"1.0 "`` (trailing space), a
  missing ``<mass>`` and a non-finite inertial ``<origin>`` all make urdfdom
  print ``Could not parse inertial element for Link [l1]`` to stderr. It then
  drops the whole ``<inertial>``, so the link silently becomes massless
  (0 kg). No exception is raised.
* An ``<inertial>`` without ``<inertia>`` keeps its mass but has zero
  rotational inertia. Tensors that are not positive definite, or that break
  the triangle inequality, are accepted silently.
* A zero axis (``<axis xyz="0 0 0"/>`` or ``<axis/>``) gives a
  ``JointModelRevoluteUnaligned`` about a zero vector, silently.
* ``lower > upper`` is accepted silently. A negative effort or velocity
  raises ``ValueError("Some components of min_effort are greater than
  max_effort")``.
* A revolute or prismatic joint without ``<limit>``, a ``<limit>`` without
  ``effort`` or ``velocity``, a robot without a name, a joint type with stray
  whitespace, and non-finite or wrong-length origins, axes or box sizes all
  raise ``ValueError("The XML stream does not contain a valid URDF model.")``,
  which does not say what is wrong. That is why a missing limit is an error
  here, not a warning.
"""

from mrms.robots.validation._bounds import check_description_bounds
from mrms.robots.validation._findings import Finding, raise_for_errors
from mrms.robots.validation._masses import check_model_masses
from mrms.robots.validation._meshes import resolve_mesh_path
from mrms.robots.validation._tree import validate_urdf_tree
from mrms.robots.validation._xml import _expat_parse as _expat_parse  # private; the tests call it
from mrms.robots.validation._xml import _max_urdf_bytes as max_urdf_bytes
from mrms.robots.validation._xml import parse_urdf, read_urdf_bytes

__all__ = [
    "MAX_URDF_BYTES",
    "Finding",
    "check_description_bounds",
    "check_model_masses",
    "max_urdf_bytes",
    "parse_urdf",
    "raise_for_errors",
    "read_urdf_bytes",
    "resolve_mesh_path",
    "validate_urdf_tree",
]

# Defined here, not in _xml, so that setting ``mrms.robots.validation.MAX_URDF_BYTES``
# changes the limit: _xml reads it from this package at every call.
MAX_URDF_BYTES: int = 20 * 1024 * 1024
"""Largest URDF accepted [bytes] (20 MiB); real arm URDFs are well under 1 MiB."""
