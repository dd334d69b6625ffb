"""The XML of a Collada (.dae) file, parsed safely: one parser for the scene reader and the mesh loader's gate.

A .dae file is XML, and XML can carry entity declarations: ``<!ENTITY a "&b;&b;...">`` nested a few levels
expands a kilobyte into gigabytes (the "billion laughs"), and ``<!ENTITY x SYSTEM "file:///...">`` reads
another file into the document (XXE). A Collada file needs neither, so :func:`parse_collada`

- parses with lxml without resolving entities, without the network, without a DTD and without
  ``huge_tree`` (libxml2's limits on depth, text size and entity amplification stay on), and
- refuses a document whose internal DTD declares any entity, so that no later parser (pycollada's, which
  turns ``huge_tree`` on) ever sees one.

Every failure is one :class:`~softrender.errors.SceneError` whose message is a phrase the caller puts after
the file's name (``cannot be read: ...``).
"""

from __future__ import annotations

from softrender.errors import SceneError

#: The namespaces of Collada 1.4 and 1.5 (a file without one is read too).
NAMESPACES = ("http://www.collada.org/2005/11/COLLADASchema", "http://www.collada.org/2008/03/COLLADASchema")


def local(tag) -> str:
    """The tag without its namespace: ``{ns}node`` -> ``node`` (comments and the like give ``""``)."""
    return tag.rpartition("}")[2] if isinstance(tag, str) else ""


def parse_collada(data: bytes):
    """The root ``<COLLADA>`` element of ``data``, parsed safely (see the module docstring).

    Raises
    ------
    SceneError
        Not well-formed XML, an entity declaration, or a root that is not ``<COLLADA>`` (no file named).
    """
    from lxml import etree

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                             huge_tree=False, remove_comments=True, remove_pis=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as e:
        raise SceneError(f"it is not well-formed XML ({e.msg})") from None
    dtd = root.getroottree().docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise SceneError("it declares XML entities, which a Collada file does not need (refused: an entity "
                         "can expand without bound or read other files)")
    if local(root.tag) != "COLLADA" or (etree.QName(root).namespace not in (None, *NAMESPACES)):
        raise SceneError(f"its root element is <{local(root.tag) or root.tag}>, not <COLLADA>")
    return root
