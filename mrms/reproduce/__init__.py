"""Reproduction of the paper's Cases 1–4, Table 1 and Example 1 (``mrms paper``)."""

from mrms.reproduce.paper import Reproduction, remark7_bound, reproduce_paper

__all__ = ["Reproduction", "remark7_bound", "reproduce_paper"]
