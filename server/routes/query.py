"""Open-vocabulary queries over stored graphs: one graph (``/query``) or many (``/v1/search``)."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Path, Request

from graphwrit3r.model.query import QueryEngine, QueryError
from graphwrit3r.schemas.query import QueryRequest, QueryResult, SearchRequest, SearchResult

from ..auth import require_api_key
from ..errors import ApiError, error_responses
from ..negotiation import accept_json
from ..state import get_state, get_storage
from ..storage.base import Storage

router = APIRouter(tags=["query"], dependencies=[Depends(require_api_key), Depends(accept_json)])

QUERY_EXAMPLE = {"text": "everything on the shelf", "top_k": 10}


def get_query_engine(request: Request) -> QueryEngine:
    """One engine per app: it caches each graph's embeddings across queries."""
    state = get_state(request)
    if state.query_engine is None:
        state.query_engine = QueryEngine()
    return state.query_engine


def _query_error(exc: QueryError) -> ApiError:
    return ApiError(413 if exc.code == "graph_too_large" else 422, exc.code, exc.message, dict(exc.details))


@router.post(
    "/v1/scene-graphs/{graph_id}/query",
    response_model=QueryResult,
    summary="Query one stored graph in plain words or with a pattern",
    openapi_extra={"requestBody": {"content": {"application/json": {"example": QUERY_EXAMPLE}}}},
    responses=error_responses(401, 404, 406, 413, 422),
)
def query_graph(
    body: QueryRequest,
    graph_id: str = Path(min_length=1, max_length=128),
    storage: Storage = Depends(get_storage),
    engine: QueryEngine = Depends(get_query_engine),
) -> QueryResult:
    graph = storage.get_graph(graph_id)
    if graph is None:
        raise ApiError(404, "graph_not_found", f"no scene graph {graph_id!r}", {"graph_id": graph_id})
    try:
        return engine.query(graph, body)
    except QueryError as exc:
        raise _query_error(exc) from None


@router.post(
    "/v1/search",
    response_model=SearchResult,
    summary="Search all stored graphs (or the listed ones), best match first",
    openapi_extra={"requestBody": {"content": {"application/json": {"example": QUERY_EXAMPLE}}}},
    responses=error_responses(401, 406, 413, 422),
)
def search_graphs(
    request: Request,
    body: SearchRequest,
    storage: Storage = Depends(get_storage),
    engine: QueryEngine = Depends(get_query_engine),
) -> SearchResult:
    limit = get_state(request).settings.max_search_graphs
    graphs = storage.iter_graphs(body.graph_ids, limit + 1)
    try:
        if len(graphs) > limit:
            raise QueryError("too_many_graphs", f"search is limited to {limit} graphs", {"limit": limit})
        return engine.search(graphs, body)
    except QueryError as exc:
        raise _query_error(exc) from None
