# magalignd for a lab server (docs/deploy.md). Build from the repository root:
#   docker build -f docker/Dockerfile -t magalign .
# Both stages install their packages with scripts/install-deps.sh and the build stage
# builds with scripts/build.sh, as the README does, so the image and a hand-built server
# cannot drift apart. The build also fetches the dashboard's npm packages from the lock
# file into web/vendor/ (the web_assets target).

FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/install-deps.sh scripts/install-deps.sh
RUN bash scripts/install-deps.sh --build && rm -rf /var/lib/apt/lists/*
COPY . .
RUN bash scripts/build.sh -DMAGALIGN_TESTS=OFF -DMAGALIGN_BENCH=OFF

FROM debian:bookworm-slim
COPY scripts/install-deps.sh /tmp/install-deps.sh
RUN bash /tmp/install-deps.sh --runtime && rm -rf /var/lib/apt/lists/* /tmp/install-deps.sh \
 && useradd --system --home-dir /var/lib/magalign --create-home --shell /usr/sbin/nologin magalign
COPY --from=build /src/build/server/magalignd /src/build/server/magalign /usr/local/bin/
COPY --from=build /src/web /usr/share/magalign/web
USER magalign
WORKDIR /var/lib/magalign
VOLUME /var/lib/magalign
EXPOSE 8080
# Not a loopback address inside the container, so auth is on (docs/api.md).
ENTRYPOINT ["magalignd"]
CMD ["--listen", "0.0.0.0:8080", "--db", "/var/lib/magalign/magalign.db", "--web-root", "/usr/share/magalign/web"]
