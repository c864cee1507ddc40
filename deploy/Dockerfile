# One image for every Wayfinder service; docker-compose.yml picks the command per service.
FROM python:3.11-slim-bookworm
WORKDIR /app
COPY . /app
RUN PYTHON=python3.11 deploy/setup.sh
ENV PATH=/app/.venv/bin:$PATH PYTHONUNBUFFERED=1
CMD ["wayfinder", "--help"]
