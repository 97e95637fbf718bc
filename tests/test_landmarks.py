"""Landmarks and ventricle labels inferred for imported models."""

from __future__ import annotations

import numpy as np

from cardiokin.geometry.ellipsoids import biv_ellipsoid, lv_ellipsoid
from cardiokin.labels import LV, RV, SEPTUM
from cardiokin.landmarks import with_landmarks, with_ventricle_labels
from cardiokin.model import Model


def unlabelled(m: Model) -> Model:
    return Model(m.points, m.tets, surfaces=m.surfaces, name=m.name)


def test_biventricle_is_split_into_lv_rv_and_septum() -> None:
    m = biv_ellipsoid(mesh_size=12.0)
    labelled, notes = with_ventricle_labels(unlabelled(m))
    assert set(np.unique(labelled.labels)) == {LV, RV, SEPTUM} and notes
    lv_endo = np.unique(m.surfaces["lv_endocardium"])
    rv_endo = np.unique(m.surfaces["rv_endocardium"])
    # Endocardial vertices belong to their own chamber or to the septum between them.
    assert not np.isin(labelled.labels[lv_endo], [RV]).any()
    assert not np.isin(labelled.labels[rv_endo], [LV]).any()
    assert labelled.cell_labels is not None and len(labelled.cell_labels) == m.n_tets


def test_labelled_or_single_chamber_models_are_left_alone() -> None:
    m = biv_ellipsoid(mesh_size=12.0)
    assert with_ventricle_labels(m)[0] is m  # already labelled
    lv = unlabelled(lv_ellipsoid(mesh_size=10.0))
    assert with_ventricle_labels(lv)[0] is lv  # no RV endocardium


def test_landmarks_of_an_open_lv() -> None:
    m = unlabelled(lv_ellipsoid(mesh_size=10.0))
    filled, notes = with_landmarks(m)
    assert filled.axis is not None and len(notes) >= 3
    apex = filled.points[filled.vertex_groups["lv_apex"][0]]
    base = filled.points[filled.vertex_groups["mitral_ring"]].mean(axis=0)
    # The ellipsoid's long axis is z with the base on top: the inferred axis points up.
    assert filled.axis[2] > 0.99 and base[2] > apex[2]
