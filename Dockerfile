# GraphWrit3R inference server (docs/docker.md: build, run, sizes, the CUDA variant).
#   CPU (default):  docker build -t graphwrit3r .
#   CUDA:           docker build -t graphwrit3r:cuda \
#                     --build-arg BASE_IMAGE=nvidia/cuda:12.6.3-cudnn-runtime-ubuntu24.04 \
#                     --build-arg TORCH_INDEX_URL=https://download.pytorch.org/whl/cu126 .
#   Run:            docker run -p 8000:8000 -v graphwrit3r-data:/data graphwrit3r
# Settings come from GRAPHWRIT3R_* environment variables (see server/settings.py).
ARG BASE_IMAGE=python:3.11-slim
FROM ${BASE_IMAGE}

# CPU-only torch by default (no CUDA libraries in the image); a CUDA base wants the index of its CUDA.
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# The slim image has Python 3.11; a CUDA (Ubuntu 24.04) base has none, and gets its own 3.12
# (the package needs >= 3.11) rather than a 3.11 that Ubuntu 24.04 does not ship.
# hadolint ignore=DL3008
RUN if ! python3 -c "import ensurepip, venv" >/dev/null 2>&1; then \
        apt-get update && apt-get install -y --no-install-recommends python3 python3-venv \
        && rm -rf /var/lib/apt/lists/*; \
    fi \
    && python3 -m venv "$VIRTUAL_ENV" \
    && pip install --no-cache-dir --upgrade "pip>=24" "setuptools>=69" "wheel>=0.43"

WORKDIR /app

# Dependencies first, from pyproject.toml alone: a code change reuses this layer (torch included).
COPY pyproject.toml ./
RUN python -c "import tomllib; print('\n'.join(tomllib.load(open('pyproject.toml', 'rb'))['project']['dependencies']))" \
        > /tmp/requirements.txt \
    && pip install --no-cache-dir --index-url "$TORCH_INDEX_URL" "$(grep '^torch==' /tmp/requirements.txt)" \
    && pip install --no-cache-dir --requirement /tmp/requirements.txt \
    && rm /tmp/requirements.txt

# Then the code, installed without touching the dependencies.
COPY setup.py README.md ./
COPY graphwrit3r ./graphwrit3r
COPY schemas ./schemas
COPY model ./model
COPY server ./server
COPY clients ./clients
RUN pip install --no-cache-dir --no-deps . \
    && graphwrit3r --version

RUN useradd --create-home --uid 10001 graphwrit3r \
    && mkdir -p /data && chown 10001:10001 /data
USER 10001

ENV GRAPHWRIT3R_HOST=0.0.0.0 \
    GRAPHWRIT3R_PORT=8000 \
    GRAPHWRIT3R_DATA_DIR=/data
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=15s --timeout=5s --start-period=120s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/readyz' % os.environ.get('GRAPHWRIT3R_PORT', '8000'), timeout=4)"]

# Exec form: SIGTERM reaches the server, which finishes or re-queues in-flight jobs before exiting.
CMD ["graphwrit3r", "serve"]
