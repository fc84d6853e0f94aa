"""``GET /v1/scene-graphs/{id}/preview``: the decimated points of the scan a graph was inferred from."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Response

from ..auth import require_api_key
from ..errors import ApiError, error_responses
from ..jobs import JobService
from ..previews import MAX_PREVIEW_POINTS, MEDIA_TYPE
from ..state import get_jobs, get_storage
from ..storage.base import Storage

router = APIRouter(prefix="/v1/scene-graphs", tags=["scene graphs"], dependencies=[Depends(require_api_key)])


@router.get(
    "/{graph_id}/preview",
    summary="The scan preview of a stored graph",
    description=(
        f"Up to {MAX_PREVIEW_POINTS:,} points of the uploaded scan (any upload format, decoded by the server): "
        "`GW3P`, uint32 n, n x 3 float32 xyz, n x 3 uint8 rgb, little-endian. Kept as long as the graph; "
        "404 `preview_not_found` for an imported graph or one stored before previews existed."
    ),
    response_class=Response,
    responses={200: {"content": {MEDIA_TYPE: {"schema": {"type": "string", "format": "binary"}}}},
               **error_responses(401, 404)},
)
def get_preview(
    graph_id: str = Path(min_length=1, max_length=128, description="A stored scene graph's id."),
    storage: Storage = Depends(get_storage),
    jobs: JobService = Depends(get_jobs),
) -> Response:
    data = jobs.previews.load(graph_id) if storage.get_graph(graph_id) is not None else None
    if data is None:
        raise ApiError(404, "preview_not_found", f"no scan preview for scene graph {graph_id!r}", {"graph_id": graph_id})
    return Response(data, media_type=MEDIA_TYPE, headers={"Cache-Control": "private, max-age=3600"})
