# The runtime image of every Wayfinder service (docker-compose.yml picks the command per service): no dev tools,
# no simulator unless asked (WAYFINDER_EXTRAS=sim, linux/amd64 only: pybullet has no aarch64 wheel), a non-root
# user in the groups that own the serial ports (dialout), the sound card (audio) and the camera (video).
# Builds for linux/amd64 and linux/arm64 (the helmet): `docker buildx build --platform linux/arm64 -f deploy/Dockerfile .`
FROM python:3.11-slim-bookworm
ARG WAYFINDER_EXTRAS=""
WORKDIR /app
COPY . /app
RUN WAYFINDER_EXTRAS="$WAYFINDER_EXTRAS" PYTHON=python3.11 deploy/setup.sh \
    && rm -rf /root/.cache/pip \
    && useradd --system --uid 1000 --home-dir /app --no-create-home --groups dialout,audio,video wayfinder \
    && mkdir -p /app/recordings && chown wayfinder:wayfinder /app/recordings
USER wayfinder
ENV PATH=/app/.venv/bin:$PATH PYTHONUNBUFFERED=1
CMD ["wayfinder", "--help"]
